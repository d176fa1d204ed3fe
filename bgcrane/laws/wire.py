"""The lifting wire's tension laws: one elementwise source for floats, arrays and traced kernels.

A wire of stiffness k [N/m] and damping c [N s/m] between the sheave and the payload has the
stretch x = max(0, l − l₀) [m] and the rate l̇ [m/s]; the spring force is S = k x and the
damper force D = c l̇ [N]. Three laws give its tension T [N] (positive pulls):

* ``'physical'``: a real wire. No force when slack (x = 0); taut, the spring-damper pulls and
  never pushes: T = max(0, S + D).
* ``'smooth_cable'``: a MuJoCo *cable* (a spatial tendon with ``springlength="0 L"``, MuJoCo's
  computation chapter, "Cables"; the law of MuJoCo 4.1 and later): spring and damper combined
  into a smooth pull-only tension, zero when slack, never negative, at most 3 S:
  T = S (1 + D / √(S² + D²)) for D ≤ 0 and T = S (1 + 2D / √(4S² + D²)) for D > 0. For small
  |D| it is S + D.
* ``'slack_damped'``: a dead-band spring with a damper that always acts (MuJoCo's tendon law
  before 4.1, and what ``springlength="eps L"`` gives in 4.1): T = S + D, so a slack wire is
  dragged by its damper and a taut one can push.

:func:`tension` is written once, with the math hooks passed in (``ops``): :data:`FLOAT_OPS`
for Python floats, the ``numpy`` module for arrays, :data:`bgcrane.numerics.codegen.TRACE_OPS` for
the compiled kernel. Every place the wire lives (``CraneSystem``,
``bgcrane.crane.rollout.CraneRollout``, the Figure 14 bond graph) calls it.
"""

from __future__ import annotations

from bgcrane.errors import InputError
from bgcrane.numerics.codegen import SCALAR_OPS

__all__ = ["FLOAT_OPS", "WIRE_LAWS", "check_law", "damper_force", "tension"]

#: The wire laws, by what they are (see the module docstring).
WIRE_LAWS = ("physical", "smooth_cable", "slack_damped")
#: Names used before the laws were named after what they are, and what they became.
_RENAMED = {"mujoco": "slack_damped"}
#: Floor of the cable law's denominator: it only keeps the unselected branch of ``where``
#: finite when S = D = 0 (a slack wire at rest); a taut wire has S > 0, so den ≥ S ≫ this.
_TINY = 5e-324


#: Hooks for :func:`tension` on Python floats (the code generator's float hooks: numpy's
#: semantics for ``maximum``, ``minimum`` and ``where``).
FLOAT_OPS = SCALAR_OPS


def check_law(law: str) -> str:
    """``law`` if it is one of :data:`WIRE_LAWS`.

    Raises:
        InputError: any other name; for a renamed one, the message says the new name.
    """
    if law in WIRE_LAWS:
        return law
    if law in _RENAMED:
        raise InputError(
            "wire_semantics",
            f"one of {WIRE_LAWS} ('{law}' was renamed '{_RENAMED[law]}', the law of MuJoCo < 4.1 "
            "tendons; MuJoCo >= 4.1 cables follow 'smooth_cable')",
            repr(law),
        )
    raise InputError("wire_semantics", f"one of {WIRE_LAWS}", repr(law))


def tension(stretch, rate, stiffness, damping, law: str, ops=FLOAT_OPS):
    """The wire's tension T [N] (positive pulls), elementwise.

    Args:
        stretch: x = max(0, l − l₀) [m], ≥ 0; a float, an array, or a traced value.
        rate: l̇ [m/s], the same kind and shape.
        stiffness: k [N/m] (> 0), a float or an array of the same shape.
        damping: c [N s/m] (≥ 0), likewise.
        law: one of :data:`WIRE_LAWS`; it selects the code (it is never traced).
        ops: the math hooks: :data:`FLOAT_OPS`, ``numpy``, or
            :data:`bgcrane.numerics.codegen.TRACE_OPS`.

    Returns:
        T, the kind and shape of ``stretch``.
    """
    spring = stiffness * stretch
    damper = damping * rate
    if law == "slack_damped":
        return spring + damper
    if law == "physical":
        return ops.where(stretch > 0.0, ops.maximum(spring + damper, 0.0), 0.0)
    if law != "smooth_cable":
        check_law(law)
    pull = damper > 0.0
    num = ops.where(pull, damper + damper, damper)
    s2 = spring * spring
    den = ops.sqrt(ops.where(pull, 4.0 * s2, s2) + damper * damper)
    return ops.where(stretch > 0.0, spring * (1.0 + num / ops.maximum(den, _TINY)), 0.0)


def damper_force(stretch, rate, stiffness, damping, law: str, ops=FLOAT_OPS):
    """The part of the tension that is not the spring's, T − k x [N]: the wire's R element
    (its power (T − k x) l̇ is what the wire dissipates). Arguments as :func:`tension`."""
    return tension(stretch, rate, stiffness, damping, law, ops) - stiffness * stretch
