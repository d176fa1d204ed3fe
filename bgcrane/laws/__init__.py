"""The constitutive laws, each written once with the math hooks (floats, arrays, tracers).

:mod:`.oil` (the oil's bulk modulus and its pressure from volume) and :mod:`.wire` (the
lifting wire's pull-only tension). Imports :mod:`bgcrane.numerics` and nothing above it.
"""
