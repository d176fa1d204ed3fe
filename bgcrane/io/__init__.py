"""What bgcrane reads: the model files and the data beside them.

:mod:`.paths` (where the shipped models, the data and the caches are), :mod:`.tomlfile` (TOML
with one-line errors naming file, key and value), :mod:`.urdf` (a URDF kinematic tree),
:mod:`.mjcf` (an MJCF tree with its closures, springs and motors), :mod:`.equipment` (the
crane's cylinders, wire, winch and payload), :mod:`.seed_published` (the seed's printed
formulas, for the audit). Imports :mod:`bgcrane.numerics` and nothing above it.
"""
