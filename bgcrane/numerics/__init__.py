"""The numerics the rest of bgcrane is written with.

:mod:`.spatial` (spatial algebra), :mod:`.codegen` (the math hooks and their tracer),
:mod:`.autodiff` (forward-mode derivatives of a trace), :mod:`.emit` (the Python and C source
emitted from a trace), :mod:`.numba_jit` (numba compilation of the emitted modules),
:mod:`.compiler` (the C compiler and the library cache of the C kernels), :mod:`.integrators`
(explicit steps) and :mod:`.stiff` (the stiff integrator).
Nothing here imports bgcrane beyond :mod:`bgcrane.errors`.
"""
