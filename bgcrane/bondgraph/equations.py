"""State equations ẋ = f(x, u) assembled numerically from a causal bond graph
(:class:`StateEquations`, :func:`assemble`), storage in derivative causality eliminated.

The element equations and the algebraic loops come from :mod:`.signal_flow`, the causality
from :mod:`.causality`; the RK4 rollout is :mod:`.rollout`, the compiled form of the same
equations :mod:`.compiled`."""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from bgcrane.bondgraph.arithmetic import (
    Affine,
    Dual,
    NotAffine,
    NotTraceable,
    solve,
    unit_duals,
)
from bgcrane.bondgraph.causality import CausalAnalysis, assign_causality
from bgcrane.bondgraph.compiled import CompiledEquations
from bgcrane.bondgraph.core import C, Env, Equation, I, Var, _InputGuard, as_values
from bgcrane.bondgraph.graph import BondGraph
from bgcrane.bondgraph.rollout import rk4_rollout
from bgcrane.bondgraph.signal_flow import _components, _is_cycle, build_equations
from bgcrane.errors import CausalityError, DifferentialIndexError, InputError, NumericalError
from bgcrane.numerics.integrators import step_count

__all__ = ["COMPLEX_STEP", "Eliminated", "StateEquations", "assemble"]

#: The imaginary step of the complex-step derivative (Squire & Trapp 1998): with no
#: subtraction its result is exact to round-off for any small step.
COMPLEX_STEP = 1e-40

#: Relative residual below which the dependent efforts/flows count as solved: far above the
#: round-off of a complex-step solution (~1e-14), far below a central difference's (~1e-9).
_SOLVED = {"complex step": 1e-11, "central differences": 1e-6}


@dataclass
class Eliminated:
    """A storage port in derivative causality, eliminated from the state.

    Its law inverted gives its output from the derivative of its input: an I receives the flow
    f and returns the effort e = M ḟ (p = M f); a linear C receives the effort e and returns
    the flow f = C ė (q = C e).

    Attributes:
        element: the element's name.
        inp: the variable it receives, (bond index, 'f' for an I | 'e' for a C).
        out: the variable it returns, (bond index, 'e' | 'f').
        gain: M (the inertia matrix) or C (the compliance matrix), (dim, dim).
    """

    element: str
    inp: Var
    out: Var
    gain: np.ndarray


class _NotAnalytic(Exception):
    """The complex-step derivative cannot pass an element (an algebraic loop on the path:
    scipy's root finder works in real numbers)."""


class StateEquations:
    """The explicit state equations of a causal bond graph.

    The state x stacks the states of the storage elements in integral causality (and of the
    detectors) in the order they were added to the graph (an IC-field contributes (θ, p));
    ``layout`` gives each one's slice.

    Storage ports in derivative causality (an I or a linear C, e.g. the translational
    inertias of the seed's Fig. 10 arm) are eliminated, as 20-sim does: their input u_d is a
    function of the states and time through the junction structure, their output is
    z_d = K_d du_d/dt (K an inertia or a compliance), and du_d/dt = J_x(u_d) ẋ + ∂u_d/∂t while
    ẋ depends on z. At each evaluation the linear equations

        (1 − K J_x B) z = K (J_x ẋ₀ + ∂u/∂t),   ẋ = ẋ₀ + B z,

    are assembled numerically (ẋ₀ the rates at z = 0, B = ∂ẋ/∂z by unit steps in z; 1 − K J_x B
    is the mass matrix of the eliminated inertias seen from their own outputs) and solved;
    J_x products are complex-step derivatives of the junction structure (exact to round-off),
    or central differences (≈1e-9 relative) when an element on the path is not complex-safe,
    which ``report()`` says. A junction structure that is not affine in z (a nonlinear
    conductance downstream) is finished by Newton steps on z. Algebraic loops are solved per
    evaluation by MINPACK's hybrid Newton method (scipy.optimize.root, 'hybr').

    Args:
        graph: the bond graph.
        analysis: its causality (from :func:`assign_causality`).

    Raises:
        CausalityError: if a port in derivative causality cannot be eliminated (not an I or a
            linear C), naming it.
        DifferentialIndexError: if an eliminated element's input is made of another one's
            output (a second derivative would be needed).
    """

    def __init__(self, graph: BondGraph, analysis: CausalAnalysis):
        self.graph = graph
        self.analysis = analysis
        self.equations, self._state_in = build_equations(graph, analysis)
        self._comps = [(c, _is_cycle(c, self.equations)) for c in _components(self.equations)]
        self.eliminated = self._eliminate(graph, analysis)
        gone = {d.element for d in self.eliminated}
        self.layout: dict[str, slice] = {}
        self.state_names: list[str] = []
        k = 0
        for el in graph.storage_elements:
            if el.name in gone:
                continue
            self.layout[el.name] = slice(k, k + el.state_size)
            self.state_names.extend(
                n
                for n in analysis.state_names
                if n.startswith(f"{el.name}.") or n.startswith(f"{el.name}[")
            )
            k += el.state_size
        self.n_states = k
        self._dims = {b.index: b.dim for b in graph.bonds}
        self._derivative_method: str | None = "complex step" if self.eliminated else None
        self._method_note = ""
        self._verified = False
        if self.eliminated:
            self._prepare_elimination()

    # -- elimination of derivative causality --------------------------------------------------
    def _eliminate(self, graph: BondGraph, analysis: CausalAnalysis) -> list[Eliminated]:
        out = []
        for key in analysis.derivative:
            name = key.split(".")[0]
            el = graph.elements[name]
            linear_c = isinstance(el, C) and getattr(el, "_stiffness", None) is not None
            if not (isinstance(el, I) or linear_c):
                raise CausalityError(
                    f"graph {graph.name!r}: {key} is in derivative causality and cannot be "
                    "eliminated (only an I or a linear C can: their laws p = M f and q = C e "
                    "are inverted); give it integral causality, e.g. with an IC-field (seed "
                    "section 3.3) or a compliant constraint"
                )
            (b,) = graph.bonds_of(el)
            if isinstance(el, I):
                out.append(Eliminated(name, (b.index, "f"), (b.index, "e"), el.mass))
            else:
                out.append(
                    Eliminated(name, (b.index, "e"), (b.index, "f"), np.linalg.inv(el._stiffness))
                )
        return out

    def _prepare_elimination(self) -> None:
        eqs = self.equations
        producer = {e.out: i for i, e in enumerate(eqs)}
        bonds = self.graph.bonds
        needed: set[int] = set()
        for d in self.eliminated:
            seen: set[int] = set()
            work = [producer[d.inp]]
            while work:
                i = work.pop()
                if i in seen:
                    continue
                seen.add(i)
                e = eqs[i]
                if e.derivative:
                    other = e.element
                    why = "its own output" if other == d.element else f"the output of {other}"
                    raise DifferentialIndexError(
                        f"graph {self.graph.name!r}: {d.element} is in derivative causality and "
                        f"its input ({bonds[d.inp[0]].name} {d.inp[1]}) is made of {why}, "
                        "also in derivative causality: eliminating it would need a second "
                        "time derivative (differential index above one)"
                    )
                work.extend(producer[v] for v in e.ins if v in producer)
            needed |= seen
        self._input_comps = [(c, cyc) for c, cyc in self._comps if needed & set(c)]
        # the components that read an eliminated output (directly or not): only they change
        # with z
        moved = {producer[d.out] for d in self.eliminated}
        self._z_comps = []
        for c, cyc in self._comps:
            if moved & set(c) or any(producer.get(v) in moved for i in c for v in eqs[i].ins):
                moved |= set(c)
                self._z_comps.append((c, cyc))
        self._z_sizes = [d.gain.shape[0] for d in self.eliminated]
        cuts = np.cumsum([0, *self._z_sizes])
        self._z_slices = [slice(a, b) for a, b in itertools.pairwise(cuts)]
        self.n_eliminated = int(cuts[-1])
        gain = np.zeros((self.n_eliminated, self.n_eliminated))
        for d, sl in zip(self.eliminated, self._z_slices, strict=True):
            gain[sl, sl] = d.gain
        self._gain = gain

    def _given(self, z: np.ndarray) -> dict[Var, np.ndarray]:
        return {d.out: z[sl] for d, sl in zip(self.eliminated, self._z_slices, strict=True)}

    def _inputs_at(self, x: np.ndarray, t: complex, like: Env | None = None) -> np.ndarray:
        """The eliminated elements' inputs (n_eliminated,) at state x and time t, which may be
        complex (or dual numbers, with ``like`` the compiled path's Env to derive the Env
        from); reading an input signal on their path raises DifferentialIndexError."""
        args = (self.unpack_any(x), {}, t, self.graph.elements)
        where = {"graph": self.graph.name, "dependent": [d.element for d in self.eliminated]}
        env = _InputGuard(*args, **where) if like is None else like.guard(*args, **where)
        vals = self._run(env, {}, self._input_comps)
        return np.concatenate([vals[d.inp] for d in self.eliminated])

    def _input_rate(self, x: np.ndarray, t: float, dx: np.ndarray, dt: float) -> np.ndarray:
        """d/dε u_d(x + ε dx, t + ε dt) at ε = 0 (n_eliminated,): the eliminated inputs'
        rate along (dx, dt), by a complex step, or central differences where it cannot pass."""
        if self._derivative_method == "complex step":
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("error", np.exceptions.ComplexWarning)
                    u = self._inputs_at(x + 1j * COMPLEX_STEP * dx, t + 1j * COMPLEX_STEP * dt)
                return np.imag(u) / COMPLEX_STEP
            except (TypeError, np.exceptions.ComplexWarning, _NotAnalytic) as exc:
                self._derivative_method = "central differences"
                self._method_note = (
                    f"the complex step cannot pass the junction structure ({type(exc).__name__}:"
                    f" {exc}); central differences are used"
                )
        return self._central_rate(x, t, dx, dt)

    def _central_rate(self, x: np.ndarray, t: float, dx: np.ndarray, dt: float) -> np.ndarray:
        size = float(np.linalg.norm(dx)) + abs(dt)
        if size == 0.0:
            return np.zeros(self.n_eliminated)
        h = 6e-6 * max(1.0, float(np.linalg.norm(x)), abs(t)) / size  # ≈ eps^(1/3) per unit
        hi = self._inputs_at(x + h * dx, t + h * dt)
        lo = self._inputs_at(x - h * dx, t - h * dt)
        return (hi - lo) / (2.0 * h)

    def _verify_complex_step(self, x: np.ndarray, t: float, dx: np.ndarray) -> None:
        """Once: the complex step against central differences, so that a modulating function
        that is not analytic (abs, max, a cast to real) cannot pass silently. Checked at the
        first evaluation where the rate is not zero (at rest both are zero and prove
        nothing)."""
        if self._derivative_method != "complex step":
            self._verified = True
            return
        cs = self._input_rate(x, t, dx, 1.0)
        if self._derivative_method != "complex step":
            self._verified = True
            return
        cd = self._central_rate(x, t, dx, 1.0)
        if not (np.any(cs) or np.any(cd)):
            return
        self._verified = True
        scale = max(float(np.linalg.norm(cs)), float(np.linalg.norm(cd)), 1e-300)
        if float(np.linalg.norm(cs - cd)) > 1e-5 * scale:
            self._derivative_method = "central differences"
            self._method_note = (
                f"the complex step differs from central differences by "
                f"{float(np.linalg.norm(cs - cd)) / scale:.1e} (relative) at the first state: "
                "an element on the path is not analytic; central differences are used"
            )

    def _solve_eliminated(
        self, x: np.ndarray, env: Env
    ) -> tuple[dict[Var, np.ndarray], np.ndarray]:
        """Every bond value and ẋ with the eliminated outputs z solved (see the class doc)."""
        t = env.t
        nz = self.n_eliminated
        vals = self._run(env, self._given(np.zeros(nz)), self._comps)
        xd0 = self._xdot(vals)
        if not self._verified:
            self._verify_complex_step(x, t, xd0)
        a = self._gain @ self._input_rate(x, t, xd0, 1.0)
        step = max(1.0, float(np.max(np.abs(a))))
        basis = np.empty((self.n_states, nz))
        for k in range(nz):
            zk = np.zeros(nz)
            zk[k] = step
            moved = self._run(env, self._given(zk), self._z_comps, base=vals)
            basis[:, k] = (self._xdot(moved) - xd0) / step
        jb = np.column_stack([self._input_rate(x, t, basis[:, k], 0.0) for k in range(nz)])
        mass = self._eliminated_mass(jb)
        try:
            inv_mass = np.linalg.inv(mass)
        except np.linalg.LinAlgError:
            raise NumericalError(
                f"graph {self.graph.name!r}: the eliminated elements "
                f"{[d.element for d in self.eliminated]} have a singular mass matrix here",
                time_s=t,
                state=x,
            ) from None
        z = inv_mass @ a
        tol = _SOLVED[self._derivative_method or "complex step"]
        vals0 = vals
        for _ in range(20):
            vals = self._run(env, self._given(z), self._z_comps, base=vals0)
            xd = self._xdot(vals)
            r = z - self._gain @ self._input_rate(x, t, xd, 1.0)
            if float(np.max(np.abs(r))) <= tol * max(step, float(np.max(np.abs(z)))):
                return vals, xd
            z = z - inv_mass @ r
        raise NumericalError(
            f"graph {self.graph.name!r}: the outputs of the eliminated elements "
            f"{[d.element for d in self.eliminated]} did not converge (residual "
            f"{float(np.max(np.abs(r))):.3g})",
            time_s=t,
            state=x,
        )

    def _eliminated_mass(self, jb: np.ndarray) -> np.ndarray:
        """1 − K J_x B (n_eliminated, n_eliminated) from J_x B (the eliminated inputs' rates
        along the columns of B): the mass matrix of the eliminated elements seen from their
        own outputs (both paths solve it)."""
        nz = self.n_eliminated
        mass = np.eye(nz) - self._gain @ jb
        return mass

    def _trace_eliminated(self, x: np.ndarray, env: Env) -> tuple[dict, np.ndarray]:
        """:meth:`_solve_eliminated` on the compiled path's tracers: the same linear equations
        (1 − K J_x B) z = K (J_x ẋ₀ + ∂u/∂t), with B = ∂ẋ/∂z and the rates J_x · and ∂/∂t of
        the eliminated inputs exact, by dual numbers (:class:`~.arithmetic.Dual`) instead of unit
        steps and complex steps, and z solved by Gaussian elimination in scalar arithmetic.

        Raises:
            NotTraceable: ẋ is not affine in z (a nonlinear element downstream of an
                eliminated output, which the reference path finishes by Newton steps).
        """
        nz = self.n_eliminated
        vals0 = self._run(env, self._given(np.zeros(nz)), self._comps)
        xd0 = self._xdot(vals0)
        # B: the z-dependent components on affine duals, z = e_k, every other value lifted
        # (zero derivatives), so that no tracer meets a dual in an operation.
        zero = (0.0,) * nz

        def lift(a):
            return np.array(
                [v if isinstance(v, Dual) else Affine(v, zero) for v in np.asarray(a).flat],
                dtype=object,
            ).reshape(np.shape(a))

        xs = lift(x)
        env_z = env.derived(
            self.unpack_any(xs),
            {k: lift(v) for k, v in env._inputs.items()},
            Affine(env.t, zero),
        )
        z = np.array(unit_duals([0.0] * nz, Affine), dtype=object)
        try:
            moved = self._run(
                env_z, self._given(z), self._z_comps, base={k: lift(v) for k, v in vals0.items()}
            )
        except NotAffine as exc:
            raise NotTraceable(
                self.graph.name,
                f"the rates are not affine in the outputs of the eliminated elements "
                f"{[d.element for d in self.eliminated]} ({exc})",
            ) from None
        xz = self._xdot(moved)
        basis = [[_der(xz[i], k) for k in range(nz)] for i in range(self.n_states)]
        # the eliminated inputs' rates along ẋ₀ (and ∂/∂t) and along each column of B
        xr = np.array([Dual(x[i], (xd0[i], *basis[i])) for i in range(self.n_states)], dtype=object)
        u = self._inputs_at(xr, Dual(env.t, (1.0, *zero)), like=env)
        a = self._gain @ np.array([_der(ui, 0) for ui in u], dtype=object)
        jb = np.array([[_der(ui, 1 + k) for k in range(nz)] for ui in u], dtype=object)
        z = solve(self._eliminated_mass(jb), a)
        vals = self._run(env, self._given(z), self._z_comps, base=vals0)
        return vals, self._xdot(vals)

    def report(self) -> dict:
        """How the equations are solved, as JSON-able data: ``states`` (count),
        ``state_names``, ``eliminated`` (elements in derivative causality, eliminated),
        ``derivative_method`` ('complex step' | 'central differences' | None) and
        ``derivative_note`` (why central differences, if they are used), ``algebraic_loops``
        (each loop's elements) and ``loop_solver`` (how they are solved per evaluation, None
        without loops)."""
        return {
            "states": self.n_states,
            "state_names": list(self.state_names),
            "eliminated": [d.element for d in self.eliminated],
            "derivative_method": self._derivative_method,
            "derivative_note": self._method_note,
            "algebraic_loops": [list(lp) for lp in self.analysis.loops],
            "loop_solver": (
                "scipy.optimize.root (MINPACK hybrid Newton) on the loop variables, each evaluation"
                if self.analysis.loops
                else None
            ),
        }

    # -- state packing ------------------------------------------------------------------------
    def pack(self, parts: Mapping[str, Any]) -> np.ndarray:
        """The state (n_states,) from a mapping storage-element name -> its state."""
        x = np.zeros(self.n_states)
        missing = set(self.layout) - set(parts)
        if missing:
            raise InputError(
                "parts", f"a state for each of {sorted(self.layout)}", f"none for {sorted(missing)}"
            )
        for name, sl in self.layout.items():
            v = np.asarray(parts[name], dtype=float).reshape(-1)
            if v.size != sl.stop - sl.start:
                raise InputError(f"parts[{name!r}]", f"{sl.stop - sl.start} values", v.size)
            x[sl] = v
        return x

    def unpack(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Mapping storage-element name -> its slice of the state x (n_states,)."""
        return self.unpack_any(self._check_x(x))

    def unpack_any(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """As :meth:`unpack`, for a state already checked (it may be complex)."""
        return {name: x[sl] for name, sl in self.layout.items()}

    def _check_x(self, x: Any) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n_states,):
            raise InputError("x", f"shape ({self.n_states},)", x.shape)
        return x

    # -- evaluation ---------------------------------------------------------------------------
    def env(self, x: np.ndarray, u: Mapping[str, Any] | None = None, t: float = 0.0) -> Env:
        """The Env that the modulating functions see at state x, inputs u, time t [s]."""
        inputs = {k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in (u or {}).items()}
        return Env(self.unpack(x), inputs, float(t), self.graph.elements)

    def evaluate(
        self, x: Any, u: Mapping[str, Any] | None = None, t: float = 0.0
    ) -> dict[Var, np.ndarray]:
        """Every bond's effort and flow at state x (n_states,), inputs u, time t [s].

        Returns:
            Mapping (bond index, 'e' | 'f') -> value (dim,).

        Raises:
            NumericalError: if an algebraic loop cannot be solved or a value is not finite.
        """
        return self._evaluate(x, u, t)[0]

    def _evaluate(
        self, x: Any, u: Mapping[str, Any] | None, t: float
    ) -> tuple[dict[Var, np.ndarray], np.ndarray]:
        x = self._check_x(x)
        env = self.env(x, u, t)
        if self.eliminated:
            vals, xd = self._solve_eliminated(x, env)
        else:
            vals = self._run(env, {}, self._comps)
            xd = self._xdot(vals)
        for k, v in vals.items():
            if not np.all(np.isfinite(v)):
                raise NumericalError(
                    f"graph {self.graph.name!r}: bond "
                    f"{self.graph.bonds[k[0]].name} {k[1]} is not finite",
                    time_s=t,
                    state=x,
                )
        return vals, xd

    def _run(
        self,
        env: Env,
        given: Mapping[Var, np.ndarray],
        comps: list[tuple[list[int], bool]],
        base: Mapping[Var, np.ndarray] | None = None,
    ) -> dict[Var, np.ndarray]:
        """Evaluate the components ``comps`` in order on top of the values ``base``;
        ``given`` holds the eliminated elements' outputs."""
        vals: dict[Var, np.ndarray] = dict(base) if base else {}
        eqs = self.equations
        for comp, cyclic in comps:
            if not cyclic:
                e = eqs[comp[0]]
                if e.derivative:
                    vals[e.out] = given[e.out]
                    continue
                if env.traced:
                    v = self._traced(e, vals, env)
                else:
                    v = e.fn([vals[v] for v in e.ins], env)
                if not (isinstance(v, np.ndarray) and v.dtype.kind in "fc"):
                    v = as_values(v)
                vals[e.out] = v
                continue
            if env.traced:
                names = sorted({eqs[i].element for i in comp})
                raise NotTraceable(
                    self.graph.name,
                    f"an algebraic loop through {names} (solved by a root finder on the "
                    "reference path)",
                )
            self._solve_loop(comp, vals, env)
        return vals

    def _traced(self, e: Equation, vals: dict, env: Env) -> np.ndarray:
        """``e`` evaluated on tracers; an element law that does not trace raises NotTraceable
        naming it."""
        try:
            return e.fn([vals[v] for v in e.ins], env)
        except (NotTraceable, NotAffine, CausalityError):
            raise
        except InputError as exc:
            if exc.argument == "u":  # an input signal missing from u: the caller's mistake
                raise
            raise self._untraceable(e, exc) from exc
        except (TypeError, ValueError, AttributeError, IndexError) as exc:
            raise self._untraceable(e, exc) from exc

    def _untraceable(self, e: Equation, exc: Exception) -> NotTraceable:
        bond = self.graph.bonds[e.out[0]].name
        return NotTraceable(
            self.graph.name,
            f"the law of {e.element} (the {'effort' if e.out[1] == 'e' else 'flow'} of "
            f"bond {bond}) does not trace: {type(exc).__name__}: {exc}",
        )

    def _solve_loop(self, comp: list[int], vals: dict, env: Env) -> None:
        """Solve an algebraic loop: the loop's outputs are the unknowns of v = F(v)."""
        from scipy.optimize import root

        if isinstance(env, _InputGuard) and np.iscomplexobj(env.t):
            raise _NotAnalytic("an algebraic loop on the path (solved in real numbers)")
        eqs = [self.equations[i] for i in comp]
        sizes = [self._dims[e.out[0]] for e in eqs]
        cuts = np.cumsum([0, *sizes])

        def residual(z: np.ndarray) -> np.ndarray:
            local = dict(vals)
            for e, a, b in zip(eqs, cuts[:-1], cuts[1:], strict=True):
                local[e.out] = z[a:b]
            return np.concatenate(
                [
                    z[a:b] - e.fn([local[v] for v in e.ins], env)
                    for e, a, b in zip(eqs, cuts[:-1], cuts[1:], strict=True)
                ]
            )

        sol = root(residual, np.zeros(cuts[-1]), method="hybr", tol=1e-14)
        if not sol.success:
            raise NumericalError(
                f"graph {self.graph.name!r}: algebraic loop through "
                f"{sorted({e.element for e in eqs})} not solved: "
                f"{sol.message}",
                time_s=env.t,
            )
        for e, a, b in zip(eqs, cuts[:-1], cuts[1:], strict=True):
            vals[e.out] = sol.x[a:b]

    def rhs(self, x: Any, u: Mapping[str, Any] | None = None, t: float = 0.0) -> np.ndarray:
        """ẋ (n_states,) at state x (n_states,), inputs u (name -> value), time t [s]."""
        return self._evaluate(x, u, t)[1]

    def _xdot(self, vals: dict[Var, np.ndarray]) -> np.ndarray:
        parts = [np.concatenate([vals[v] for v in self._state_in[name]]) for name in self.layout]
        if any(p.dtype == object for p in parts):  # tracers: the layout's slices in order
            return np.concatenate(parts).astype(object)
        xd = np.zeros(self.n_states)
        for sl, part in zip(self.layout.values(), parts, strict=True):
            xd[sl] = part
        return xd

    def power(self, vals: dict[Var, np.ndarray]) -> dict[str, float]:
        """Power on every bond [W], e·f, positive along its half-arrow, from :meth:`evaluate`."""
        return {
            b.name: float(vals[(b.index, "e")] @ vals[(b.index, "f")]) for b in self.graph.bonds
        }

    def simulate(
        self,
        x0: Any,
        *,
        dt_s: float,
        duration_s: float,
        u: Mapping[str, Any] | Callable[[float, np.ndarray], Mapping] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Fixed-step classical Runge-Kutta (RK4) rollout from x0.

        Args:
            x0: initial state (n_states,).
            dt_s: step [s].
            duration_s: duration [s], a whole number of steps
                (:func:`~bgcrane.numerics.integrators.step_count`).
            u: constant inputs (name -> value), or a function (t, x) -> inputs.

        Returns:
            (t, X): times (k+1,) [s] and states (k+1, n_states).
        """
        step_count(duration_s, dt_s)  # the times checked first
        return rk4_rollout(self.rhs, self._check_x(x0), dt_s=dt_s, duration_s=duration_s, u=u)

    def compiled(self, *, backend: str = "auto") -> Any:
        """These equations traced once into a compiled kernel: a
        :class:`CompiledEquations` with ``rhs`` (also over a
        batch) and an RK4 ``simulate`` of the same signature and semantics as this object's,
        equal to them to round-off (one per backend, kept).

        Args:
            backend: ``"auto"`` (numba when it imports, else the generated module run by
                Python), ``"numba"`` or ``"python"``.
        """
        cache = self.__dict__.setdefault("_compiled", {})
        if backend not in cache:
            cache[backend] = CompiledEquations(self, backend=backend)
        return cache[backend]


def _der(value: Any, k: int) -> Any:
    """The k-th derivative of a dual number, 0.0 for a value without."""
    return value.der[k] if isinstance(value, Dual) else 0.0


def assemble(graph: BondGraph) -> StateEquations:
    """Assign causality to ``graph`` (SCAP) and assemble its explicit state equations.

    Raises:
        CausalityError: if the graph has no consistent causality or needs derivative causality.
    """
    return StateEquations(graph, assign_causality(graph))
