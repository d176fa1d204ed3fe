"""The numerics the rest of bgcrane is written with.

:mod:`.spatial` (spatial algebra), :mod:`.codegen` (the math hooks, their tracer, the code
generator and its compiled modules), :mod:`.compiler` (the C compiler and the library cache of
the C kernels), :mod:`.integrators` (explicit steps) and :mod:`.stiff` (the stiff integrator).
Nothing here imports bgcrane beyond :mod:`bgcrane.errors`.
"""
