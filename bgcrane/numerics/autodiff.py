"""Forward-mode automatic differentiation of a trace, as another trace.

:func:`differentiate` replays the lines a :class:`bgcrane.numerics.codegen.Trace` recorded,
carrying beside each value its partial derivatives (the stiff integrator's Jacobian ∂f/∂y and
∂f/∂t, :mod:`bgcrane.numerics.stiff`). Its job is the derivatives only: the tracer and its
hooks are :mod:`bgcrane.numerics.codegen`'s.
"""

from __future__ import annotations

import re

from bgcrane.errors import InputError
from bgcrane.numerics.codegen import TRACE_OPS, Trace, Var, _binary

__all__ = ["differentiate"]

_UNARY_CALL = re.compile(r"^np\.(tan|sqrt|cos|sin|log|exp|expm1|log1p)\((\w+)\)$")
_BINARY_CALL = re.compile(r"^_(maximum|minimum)\(([^,]+), ([^)]+(?:\))?)\)$")
_TERNARY = re.compile(r"^(\S+) if (\S+) else (\S+)$")
_POWER = re.compile(r"^(\w+) \*\* (\S+)$")
_NEGATION = re.compile(r"^-(\w+)$")
_BINARY = re.compile(r"^(\S+) (\+|-|\*|/|>=|<=|>|<) (\S+)$")


def _value(token: str, vals: dict):
    """The traced value of an operand in a recorded line: a name, or a literal float."""
    if token in vals:
        return vals[token]
    return float(token.strip("()"))


def differentiate(lines: list[str], inputs: list[str], outputs: list, *, wrt=None):
    """Forward-mode automatic differentiation of a traced function, as a traced function.

    ``lines`` and ``outputs`` are a trace over the variables ``inputs`` (:attr:`Trace.lines`
    and the values it returned). Each line is replayed on a new :class:`Trace`, with, beside
    its value, its partial derivatives with respect to the inputs ``wrt`` (default all) it
    depends on, by the rules of each operation (sum, product and quotient rules; the chain
    rule through the math hooks; ``maximum``, ``minimum`` and ``where`` pass on the partials
    of the operand they select, so a kink's derivative is the one-sided derivative of the
    branch taken; comparisons have none). The partials are themselves traced operations on
    the same values, so they are exact to round-off (no finite differences), sparse (only
    the inputs a value depends on) and share their subexpressions with the values.

    Args:
        lines: the recorded body. inputs: the traced inputs' names.
        outputs: the function's values (:class:`Var` or numbers).
        wrt: names of the inputs to differentiate by (default ``inputs``).

    Returns:
        (trace, values, jacobian): the new :class:`Trace`, the outputs' values in it, and
        ``jacobian[i][j]`` = ∂ output i / ∂ ``wrt[j]`` (:class:`Var` or a number).

    Raises:
        InputError: a line this function does not know how to differentiate.
    """
    wrt = list(inputs if wrt is None else wrt)
    tr = Trace()
    vals: dict[str, object] = {name: tr.var(name) for name in inputs}
    ders: dict[str, dict[str, object]] = {name: {} for name in inputs}
    for name in wrt:
        ders[name] = {name: 1.0}
    ops = TRACE_OPS

    def d(token):
        return ders.get(token, {})

    def combine(pa, pb, fa, fb):
        """Σ fa(∂a) + fb(∂b) over the union of the partials' keys."""
        out = {}
        for key in list(pa) + [k for k in pb if k not in pa]:
            terms = []
            if key in pa:
                terms.append(fa(pa[key]))
            if key in pb:
                terms.append(fb(pb[key]))
            out[key] = terms[0] if len(terms) == 1 else terms[0] + terms[1]
        return out

    def select(cond, pa, pb):
        out = {}
        for key in list(pa) + [k for k in pb if k not in pa]:
            out[key] = ops.where(cond, pa.get(key, 0.0), pb.get(key, 0.0))
        return out

    for line in lines:
        target, expr = line.split(" = ", 1)
        m = _UNARY_CALL.match(expr)
        if m:
            fname, arg = m.groups()
            a, pa = _value(arg, vals), d(arg)
            r = getattr(ops, fname)(a)
            if fname == "tan":
                slope = 1.0 + r * r
            elif fname == "sqrt":
                slope = 0.5 / r
            elif fname == "cos":
                slope = -ops.sin(a)
            elif fname == "sin":
                slope = ops.cos(a)
            elif fname == "log":
                slope = 1.0 / a
            elif fname == "exp":
                slope = r
            elif fname == "expm1":
                slope = r + 1.0
            else:  # log1p
                slope = 1.0 / (1.0 + a)
            vals[target], ders[target] = r, {k: slope * x for k, x in pa.items()}
            continue
        m = _BINARY_CALL.match(expr)
        if m:
            fname, x, y = m.groups()
            a, b = _value(x, vals), _value(y, vals)
            r = getattr(ops, fname)(a, b)
            # numpy's rule: the first operand when it is NaN or wins (ties: the first).
            cond = (a >= b) if fname == "maximum" else (a <= b)
            vals[target], ders[target] = r, select(cond, d(x), d(y))
            continue
        m = _TERNARY.match(expr)
        if m:
            x, c, y = m.groups()
            cond = _value(c, vals)
            vals[target] = ops.where(cond, _value(x, vals), _value(y, vals))
            ders[target] = select(cond, d(x), d(y))
            continue
        m = _POWER.match(expr)
        if m:
            x, c = m.groups()
            a, e = _value(x, vals), float(c.strip("()"))
            r = a**e
            slope = e * a ** (e - 1.0)
            vals[target], ders[target] = r, {k: slope * p for k, p in d(x).items()}
            continue
        m = _NEGATION.match(expr)
        if m:
            x = m.group(1)
            vals[target] = -_value(x, vals)
            ders[target] = {k: -p for k, p in d(x).items()}
            continue
        m = _BINARY.match(expr)
        if m:
            x, op, y = m.groups()
            a, b = _value(x, vals), _value(y, vals)
            pa, pb = d(x), d(y)
            if op in (">", "<", ">=", "<="):
                vals[target], ders[target] = _binary(op, a, b), {}
            elif op == "+":
                vals[target] = a + b
                ders[target] = combine(pa, pb, lambda p: p, lambda p: p)
            elif op == "-":
                vals[target] = a - b
                ders[target] = combine(pa, pb, lambda p: p, lambda p: -p)
            elif op == "*":
                vals[target] = a * b
                ders[target] = combine(pa, pb, lambda p, b=b: b * p, lambda p, a=a: a * p)
            else:  # a / b: (∂a − r ∂b) / b
                r = a / b
                vals[target] = r
                ders[target] = combine(
                    pa, pb, lambda p, b=b: p / b, lambda p, b=b, r=r: -(r * p) / b
                )
            continue
        raise InputError("traced line", "an operation differentiate knows", line)

    def out_value(o):
        return vals[o.name] if isinstance(o, Var) else o

    values = [out_value(o) for o in outputs]
    jac = []
    for o in outputs:
        partials = ders.get(o.name, {}) if isinstance(o, Var) else {}
        jac.append([partials.get(name, 0.0) for name in wrt])
    return tr, values, jac
