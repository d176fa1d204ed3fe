"""What bgcrane reads: the model files and the data beside them.

:mod:`.tomlfile` (TOML with one-line errors naming file, key and value), :mod:`.xmlfile` (an
XML model file parsed without trusting it), :mod:`.chain` (the kinematic description read into),
:mod:`.urdf_checks` (a URDF's raw XML checked), :mod:`.urdf` (a URDF kinematic tree),
:mod:`.mjcf` (an MJCF tree with its closures, springs and motors),
:mod:`.equipment` (the crane's cylinders, wire, winch and payload), :mod:`.seed_published`
(the seed's printed formulas, for the audit). Where the files are is :mod:`bgcrane.paths`.
Imports :mod:`bgcrane.numerics` and nothing above it.
"""
