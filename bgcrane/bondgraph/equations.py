"""State equations ẋ = f(x, u) assembled numerically from a causal bond graph, and the same
equations traced once into a compiled kernel (:class:`CompiledEquations`, the last section).

The element equations and the algebraic loops come from :mod:`.signal_flow` (their names are
this module's too); the causality from :mod:`.causality`.
"""

from __future__ import annotations

import itertools
import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from bgcrane.bondgraph.causality import CausalAnalysis, assign_causality
from bgcrane.bondgraph.core import (
    DUAL_OPS,
    Affine,
    BondGraph,
    C,
    Dual,
    Env,
    I,
    NotAffine,
    NotTraceable,
    as_values,
    ops_of,
    solve,
    unit_duals,
)
from bgcrane.bondgraph.signal_flow import (
    Equation,
    Var,
    _components,
    _is_cycle,
    algebraic_loops,
    build_equations,
    derivative_output,
)
from bgcrane.errors import CausalityError, DifferentialIndexError, InputError, NumericalError
from bgcrane.numerics.codegen import (
    MAXIMUM_SOURCE,
    MINIMUM_SOURCE,
    Trace,
    _operand,
    compile_module,
    live_lines,
    resolve_backend,
)
from bgcrane.numerics.codegen import Var as _Tracer
from bgcrane.rigid.joint_space import mass_matrix
from bgcrane.rigid.kernels import _snapped
from bgcrane.rigid.kinematics import frame_of
from bgcrane.rigid.newton_euler import bias, link_constants, link_frames

__all__ = [
    "KERNEL_SIGNATURES",
    "CompiledEquations",
    "Eliminated",
    "Equation",
    "StateEquations",
    "TracedDynamics",
    "TracedEnv",
    "algebraic_loops",
    "assemble",
    "build_equations",
    "derivative_output",
    "kernel_source",
    "rk4_rollout",
    "rk4_steps",
]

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


class _InputGuard(Env):
    """The Env of the eliminated elements' inputs: reading an input signal there is refused
    (its derivative is not known: inputs are held per step)."""

    def __init__(self, *args: Any, graph: str, dependent: list[str]):
        super().__init__(*args)
        self._where = (graph, dependent)

    def input(self, name: str) -> np.ndarray:
        graph, dependent = self._where
        raise DifferentialIndexError(
            f"graph {graph!r}: the input of {', '.join(dependent)} (derivative causality) reads "
            f"the input signal {name!r}, whose time derivative is not known (inputs are held "
            "per step): make that source a function of time or of the states, or give the "
            "element integral causality"
        )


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
        the eliminated inputs exact, by dual numbers (:class:`~.core.Dual`) instead of unit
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
        t_final_s: float,
        dt_s: float,
        u: Mapping[str, Any] | Callable[[float, np.ndarray], Mapping] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Fixed-step classical Runge-Kutta (RK4) rollout from x0.

        Args:
            x0: initial state (n_states,).
            t_final_s: end time [s].
            dt_s: step [s]; the last step ends exactly at t_final_s.
            u: constant inputs (name -> value), or a function (t, x) -> inputs.

        Returns:
            (t, X): times (k+1,) [s] and states (k+1, n_states).
        """
        rk4_steps(t_final_s, dt_s)  # the times checked first
        return rk4_rollout(self.rhs, self._check_x(x0), t_final_s=t_final_s, dt_s=dt_s, u=u)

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


def rk4_steps(t_final_s: float, dt_s: float) -> tuple[int, float]:
    """(steps, h): the fixed steps of a rollout to t_final_s [s] no longer than dt_s [s],
    the last ending exactly at t_final_s."""
    if not (dt_s > 0 and t_final_s > 0):
        raise InputError("dt_s/t_final_s", "positive times", (dt_s, t_final_s))
    steps = int(np.ceil(t_final_s / dt_s - 1e-9))
    return steps, t_final_s / steps


def rk4_rollout(
    rhs: Callable[[np.ndarray, Any, float], np.ndarray],
    x0: np.ndarray,
    *,
    t_final_s: float,
    dt_s: float,
    u: Mapping[str, Any] | Callable[[float, np.ndarray], Mapping] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Classical RK4 from x0 (n,) with ``rhs(x, u, t)``: inputs ``u`` constant or ``u(t, x)``
    (x the step's start state) at each stage; the steps of :func:`rk4_steps`.

    Returns:
        (t, X): times (k+1,) [s] and states (k+1, n).
    """
    steps, h = rk4_steps(t_final_s, dt_s)
    ufun = u if callable(u) else (lambda t, x: u)
    x = np.array(x0, dtype=float)
    out = np.empty((steps + 1, x.size))
    out[0] = x
    for k in range(steps):
        t = k * h
        k1 = rhs(x, ufun(t, x), t)
        k2 = rhs(x + 0.5 * h * k1, ufun(t + 0.5 * h, x), t + 0.5 * h)
        k3 = rhs(x + 0.5 * h * k2, ufun(t + 0.5 * h, x), t + 0.5 * h)
        k4 = rhs(x + h * k3, ufun(t + h, x), t + h)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        out[k + 1] = x
    return np.linspace(0.0, t_final_s, steps + 1), out


def _der(value: Any, k: int) -> Any:
    """The k-th derivative of a dual number, 0.0 for a value without."""
    return value.der[k] if isinstance(value, Dual) else 0.0


def assemble(graph: BondGraph) -> StateEquations:
    """Assign causality to ``graph`` (SCAP) and assemble its explicit state equations.

    Raises:
        CausalityError: if the graph has no consistent causality or needs derivative causality.
    """
    return StateEquations(graph, assign_causality(graph))


# ---------------------------------------------------------------------------------------------
# The compiled path: the equations traced once into a kernel
# ---------------------------------------------------------------------------------------------
#
# A bond graph's state equations traced once into a compiled kernel.
#
# :class:`CompiledEquations` evaluates a :class:`~bgcrane.bondgraph.StateEquations` once on
# tracers (:class:`bgcrane.numerics.codegen.Var` in numpy object arrays, a :class:`TracedEnv`)
# instead of numbers: the same element equations in the same order (:meth:`StateEquations._run`),
# the same laws of the graph's elements, so the assembly of the graph becomes straight-line scalar
# code ``rhs(x0.., u0.., t) -> ẋ`` with the graph's constants folded in. Storage in derivative
# causality (the seed's Fig. 10) is eliminated by the same linear equations as on the
# reference path, their derivatives by dual numbers
# (:meth:`StateEquations._trace_eliminated`); a model's terms (an IC-field's M and ∂M/∂θ,
# gravity, Jacobians) come from :class:`TracedDynamics`.
#
# The generated module has ``rhs``, a loop over a batch of states ``rhs_batch`` and the
# classical RK4 rollout ``rollout`` with the operations of :meth:`StateEquations.simulate` in
# its order; numba compiles it (IEEE semantics, no fast-math; cached on disk,
# :func:`bgcrane.paths.kernel_cache_dir`), or, without numba, Python runs the same
# module. The compiled values differ from :meth:`StateEquations.rhs` by round-off only (another
# summation order, another linear solver: tests/test_bondgraph_compiled.py).
#
# Not traced (:class:`~bgcrane.bondgraph.core.NotTraceable`, naming the element): an
# algebraic loop (solved by a root finder per evaluation on the reference path; no shipped
# graph has one), a law that casts to float or branches on a value, a junction structure that
# is not affine in the eliminated outputs, the moving-base IC-field (its spatial algebra is
# numpy's). The checks that branch on values (a chamber's volume or oil content <= 0, any bond
# not finite) become one check that ẋ, or the rollout's states, are finite.

# -- a model's terms on tracers


def _vec_add(a, b):
    return tuple(x + y for x, y in zip(a, b, strict=True))


def _mat_vec(m, x):
    return tuple(_sum_terms(m[i][j] * x[j] for j in range(3)) for i in range(3))


def _mat_mat(a, b):
    return tuple(
        tuple(_sum_terms(a[i][k] * b[k][j] for k in range(3)) for j in range(3)) for i in range(3)
    )


def _sum_terms(terms):
    """Σ of ``terms`` in order (from 0.0, which the tracer folds away)."""
    total = 0.0
    for t in terms:
        total = total + t
    return total


class TracedDynamics:
    """A fixed-base :class:`bgcrane.Model`'s terms at traced joint values, from the scalar
    source of its compiled kernels: M by the composite-rigid-body algorithm and g by
    Newton-Euler (:mod:`bgcrane.rigid.newton_euler`), the body poses by composing its link frames,
    and every derivative (∂M/∂θ, point Jacobians, cylinder moment arms dL/dθ) by forward-mode
    dual numbers over them (exact to round-off). The methods take and return numpy object
    arrays with the shapes of the model's own methods (one state).

    Args:
        model: a :class:`bgcrane.Model` (fixed base).

    Raises:
        InputError: not a fixed-base model.
    """

    def __init__(self, model: Any):

        chain = getattr(model, "chain", None)
        if chain is None or getattr(model, "floating", False):
            raise InputError("system", "a fixed-base bgcrane.Model to trace", type(model).__name__)
        self.model = model
        self.chain = chain
        self.links = tuple(_snapped(link) for link in link_constants(chain))
        self.parents = tuple(chain.parents)
        self.n = len(self.links)
        self.accel0 = tuple(-float(x) for x in np.asarray(model.gravity_m_s2, dtype=float))
        self._memo: dict = {}

    # -- helpers -----------------------------------------------------------------------------
    def _q(self, q) -> list:
        q = list(np.asarray(q, dtype=object).reshape(-1))
        if len(q) != self.n:
            raise InputError("q", f"{self.n} joint values", len(q))
        if any(isinstance(x, Dual) for x in q):
            raise InputError("q", "joint values without derivatives (no nested duals)", q)
        return q

    def _key(self, what: str, q: list, *extra) -> tuple:
        return (what, tuple(x.name if isinstance(x, _Tracer) else float(x) for x in q), *extra)

    def _cached(self, key, compute):
        if key not in self._memo:
            self._memo[key] = compute()
        return self._memo[key]

    def _joints(self, q: list) -> list:
        out = []
        for x, link in zip(q, self.links, strict=True):
            ops = ops_of(x)
            out.append((ops.cos(x), ops.sin(x)) if link.revolute else x)
        return out

    def _poses(self, joints) -> list:
        """Each body's (R, p) in the world (the root's frame)."""

        frames = link_frames(self.links, joints)
        identity = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
        poses: list = []
        for i, (rot, p) in enumerate(frames):
            parent = self.parents[i]
            prot, ppos = (identity, (0.0, 0.0, 0.0)) if parent < 0 else poses[parent]
            poses.append((_mat_mat(prot, rot), _vec_add(ppos, _mat_vec(prot, p))))
        return poses

    def _point(self, joints, link: str, point_m) -> tuple:

        fr = frame_of(self.chain, link)
        pl = np.asarray(fr.placement, dtype=float)
        local = pl[:3, :3] @ np.asarray(point_m, dtype=float) + pl[:3, 3]
        local = tuple(float(x) for x in local)
        if fr.body < 0:
            return local
        rot, pos = self._poses(joints)[fr.body]
        return _vec_add(pos, _mat_vec(rot, local))

    def _ad(self, q: list) -> list:
        return self._joints(unit_duals(q))

    @staticmethod
    def _parts(x, n: int) -> tuple:
        if isinstance(x, Dual):
            return x.value, x.der
        return x, (0.0,) * n

    # -- the model's terms -------------------------------------------------------------------
    def _mass_terms(self, q: list):

        def compute():
            n = self.n
            m = mass_matrix(self.links, self._ad(q), self.parents)
            value = np.empty((n, n), dtype=object)
            der = np.empty((n, n, n), dtype=object)
            for i in range(n):
                for j in range(n):
                    v, d = self._parts(m[i][j], n)
                    value[i, j] = v
                    der[:, i, j] = d
            return value, der

        return self._cached(self._key("M", q), compute)

    def mass_matrix(self, q) -> np.ndarray:
        """M(θ) (n, n) [kg m², kg m, kg]."""
        return self._mass_terms(self._q(q))[0]

    def mass_matrix_derivative(self, q) -> np.ndarray:
        """∂M/∂θ (n, n, n), [k, i, j] = ∂M_ij/∂θ_k."""
        return self._mass_terms(self._q(q))[1]

    def gravity_torque(self, q) -> np.ndarray:
        """g(θ) = ∂V/∂θ (n,) [N m or N] (Newton-Euler at rest with the root accelerating
        against gravity)."""

        q = self._q(q)
        zero3 = (0.0, 0.0, 0.0)

        def compute():
            g = bias(
                self.links, self._joints(q), [0.0] * self.n, zero3, zero3, self.accel0, None,
                self.parents,
            )  # fmt: skip
            return np.array(list(g), dtype=object)

        return self._cached(self._key("g", q), compute)

    def point_position(self, q, link: str, point_m=(0.0, 0.0, 0.0)) -> np.ndarray:
        """World position (3,) [m] of a point fixed in ``link`` (a link or fixed frame)."""
        q = self._q(q)
        key = self._key("p", q, link, tuple(float(x) for x in point_m))
        return self._cached(
            key, lambda: np.array(list(self._point(self._joints(q), link, point_m)), dtype=object)
        )

    def _point_terms(self, q: list, link: str, point_m):
        def compute():
            n = self.n
            p = self._point(self._ad(q), link, point_m)
            value = np.empty(3, dtype=object)
            jac = np.empty((3, n), dtype=object)
            for r in range(3):
                v, d = self._parts(p[r], n)
                value[r] = v
                jac[r, :] = d
            return value, jac

        return self._cached(self._key("J", q, link, tuple(float(x) for x in point_m)), compute)

    def point_jacobian(self, q, link: str, point_m=(0.0, 0.0, 0.0)) -> np.ndarray:
        """∂p/∂θ (3, n) of a point fixed in ``link``: its world velocity is J θ̇."""
        return self._point_terms(self._q(q), link, point_m)[1]

    def cylinder_moment_arms(self, cylinder: Any, q) -> np.ndarray:
        """dL/dθ (n,) [m/rad] of a cylinder, L = |p_rod − p_base| its length [m]
        (:func:`bgcrane.crane.cylinders.cylinder_moment_arms` on the reference path)."""
        q = self._q(q)

        def compute():
            n = self.n
            joints = self._ad(q)
            rod = self._point(joints, cylinder.rod_link, cylinder.rod_point_m)
            base = self._point(joints, cylinder.base_link, cylinder.base_point_m)
            d = [a - b for a, b in zip(rod, base, strict=True)]
            length = DUAL_OPS.sqrt(_sum_terms(x * x for x in d))
            return np.array(list(self._parts(length, n)[1]), dtype=object)

        return self._cached(self._key("arm", q, cylinder.name), compute)

    def transformer_matrix(self, equipment: Any, q) -> np.ndarray:
        """The seed's T(θ) (n, 1 + ncyl): column 0 the slew motor's unit vector, column 1 + c
        cylinder c's dL/dθ (:func:`bgcrane.crane.cylinders.transformer_matrix`, method 'general',
        on the reference path)."""
        cyls = list(equipment.cylinders.values())
        out = np.full((self.n, 1 + len(cyls)), 0.0, dtype=object)
        out[self.chain.joint_names.index(equipment.slew_motor.joint), 0] = 1.0
        for c, cyl in enumerate(cyls):
            out[:, 1 + c] = self.cylinder_moment_arms(cyl, q)
        return out


#: numba signatures of the generated loops (C-contiguous float64 arrays).
KERNEL_SIGNATURES = {
    "rhs_batch": "void(f8[:, ::1], f8[:, ::1], f8[::1], f8[:, ::1])",
    "rollout": "void(f8[:, ::1], f8[:, ::1], f8, f8, f8, i8, f8[:, :, ::1])",
}


class TracedEnv(Env):
    """The :class:`~bgcrane.bondgraph.core.Env` of a trace: states, inputs and time are
    tracers (or dual numbers), and :meth:`dynamics` gives a model's
    :class:`TracedDynamics` (one per model and trace, so that its
    terms are computed once)."""

    traced = True

    def __init__(self, *args: Any, cache: dict | None = None, **kwargs: Any):
        super().__init__(*args, **kwargs)
        self._cache = {} if cache is None else cache

    def dynamics(self, system: Any) -> TracedDynamics:
        """The traced terms of ``system`` (a fixed-base :class:`bgcrane.Model`)."""
        entry = self._cache.get(id(system))
        if entry is None:
            entry = self._cache[id(system)] = (system, TracedDynamics(system))
        return entry[1]

    def derived(self, states: dict, inputs: dict, t: Any) -> TracedEnv:
        """An Env of other values in the same trace (sharing the traced model terms)."""
        return TracedEnv(states, inputs, t, self._elements, cache=self._cache)

    def guard(self, *args: Any, graph: str, dependent: list[str]) -> TracedEnv:
        """The Env of the eliminated elements' inputs (reading an input signal is refused)."""
        return _TracedGuard(*args, graph=graph, dependent=dependent, cache=self._cache)


class _TracedGuard(TracedEnv, _InputGuard):
    """:class:`TracedEnv` with the input guard of the elimination."""


def _join(names) -> str:
    return ", ".join(names)


def kernel_source(lines: list[str], outputs: list, *, n: int, nu: int, label: str = "") -> str:
    """Python source of the compiled module of a traced right-hand side ẋ = f(x, u, t).

    The module defines ``_maximum``/``_minimum`` (numpy's rules), ``rhs(x0.., u0.., t)``
    returning the n rates (the traced ``lines`` and ``outputs``), and two loops:

    * ``rhs_batch(x, u, t, out)``: x, out (batch, n), u (batch, nu), t (batch,);
    * ``rollout(x_init, u_tab, h, half, sixth, steps, out)``: classical RK4 from x_init
      (batch, n) with the inputs u_tab (batch, nu) held, h the step [s], ``half`` = 0.5 h and
      ``sixth`` = h/6;
      the operations of :meth:`StateEquations.simulate` in its order (stage times k h,
      k h + half, k h + h; stages y + half f₁, y + half f₂, y + h f₃; the update
      y + sixth (((f₁ + 2 f₂) + 2 f₃) + f₄)); the states to out (batch, steps + 1, n).

    Args:
        lines: the traced body over ``x0..``, ``u0..``, ``t``. outputs: the n rates
            (:class:`bgcrane.numerics.codegen.Var` or numbers). n: states (>= 1). nu: inputs.
            label: a comment line.
    """
    xs = [f"x{i}" for i in range(n)]
    us = [f"u{i}" for i in range(nu)]
    body = [f"def rhs({_join([*xs, *us, 't'])}):"]
    body += [f"    {line}" for line in lines]
    body.append(f"    return ({''.join(_operand(o) + ', ' for o in outputs)})")
    res = [f"r{i}" for i in range(n)]
    call = _join([f"x[b, {i}]" for i in range(n)] + [f"u[b, {i}]" for i in range(nu)] + ["t[b]"])
    batch = [
        "def rhs_batch(x, u, t, out):",
        "    for b in range(x.shape[0]):",
        f"        {''.join(r + ', ' for r in res)}= rhs({call})",
        *(f"        out[b, {i}] = r{i}" for i in range(n)),
    ]

    def stage(k: str, y: str, when: str) -> str:
        args = _join([f"{y}{i}" for i in range(n)] + us + [when])
        return f"            {''.join(f'{k}{i}, ' for i in range(n))}= rhs({args})"

    roll = [
        "def rollout(x_init, u_tab, h, half, sixth, steps, out):",
        "    for b in range(x_init.shape[0]):",
        *(f"        y{i} = x_init[b, {i}]" for i in range(n)),
        *(f"        out[b, 0, {i}] = y{i}" for i in range(n)),
        *(f"        u{i} = u_tab[b, {i}]" for i in range(nu)),
        "        for step in range(steps):",
        "            t = step * h",
        stage("f", "y", "t"),
        *(f"            ya{i} = y{i} + half * f{i}" for i in range(n)),
        stage("g", "ya", "t + half"),
        *(f"            yb{i} = y{i} + half * g{i}" for i in range(n)),
        stage("p", "yb", "t + half"),
        *(f"            yc{i} = y{i} + h * p{i}" for i in range(n)),
        stage("r", "yc", "t + h"),
        *(
            f"            y{i} = y{i} + sixth * (((f{i} + 2.0 * g{i}) + 2.0 * p{i}) + r{i})"
            for i in range(n)
        ),
        *(f"            out[b, step + 1, {i}] = y{i}" for i in range(n)),
    ]
    header = [
        f'"""Bond-graph kernel generated by bgcrane.bondgraph.equations (n = {n}, nu = {nu}).',
        *([label] if label else []),
        '"""',
        "",
        "import numpy as np",
        "",
    ]
    return "\n".join([*header, MAXIMUM_SOURCE, MINIMUM_SOURCE, *body, "", *batch, "", *roll, ""])


class _Kernel:
    """The compiled loops of one input signature."""

    def __init__(self, source: str, backend: str, lines: int):
        self.source = source
        self.backend = backend
        self.lines = lines
        self.seconds = 0.0
        if backend == "numba":
            self._module = compile_module(
                source, signatures=KERNEL_SIGNATURES, helpers=("_maximum", "_minimum", "rhs")
            )
            self._namespace = None
        else:
            self._module = None
            self._namespace = {"np": np}
            exec(compile(source, "<bgcrane.bondgraph kernel>", "exec"), self._namespace)

    def function(self, name: str) -> Callable:
        if self._module is None:
            return self._namespace[name]
        fn, seconds = self._module.function(name)
        self.seconds += seconds
        return fn


class CompiledEquations:
    """The state equations of a causal bond graph as a compiled kernel.

    Made by :meth:`StateEquations.compiled`; traced and compiled on first use, once per set
    of input names and sizes (the inputs are the kernel's arguments ``u0..`` in sorted
    name order). :meth:`rhs` and :meth:`simulate` take what those of
    :class:`~bgcrane.bondgraph.StateEquations` take (and a batch of states).

    Args:
        equations: the reference equations.
        backend: ``"numba"``, ``"python"`` (the generated module without a compiler) or
            ``"auto"`` (numba when it imports).

    Attributes:
        equations: the reference :class:`~bgcrane.bondgraph.StateEquations`.
        backend: the backend that runs.

    Raises:
        InputError: an unknown backend, or ``"numba"`` without numba.
    """

    def __init__(self, equations: StateEquations, *, backend: str = "auto"):
        if equations.n_states < 1:
            raise InputError("equations", "a graph with a state to integrate", 0)
        self.equations = equations
        self.backend = resolve_backend(backend, ("auto", "numba", "python"), "python")
        self._kernels: dict[tuple, _Kernel] = {}
        self.trace_seconds = 0.0

    @property
    def n_states(self) -> int:
        """Number of states."""
        return self.equations.n_states

    # -- tracing -----------------------------------------------------------------------------
    def trace(self, inputs: Mapping[str, int] | None = None) -> tuple[list[str], list, list]:
        """The traced right-hand side: (live lines, the n rates (_Tracer or float), the input
        names in the order of ``u0..`` with their sizes).

        Args:
            inputs: input name -> size (default none).

        Raises:
            NotTraceable: the graph's equations do not trace (naming why).
        """
        eq = self.equations
        sig = self._signature_of_sizes(inputs or {})
        trace = Trace()
        x = np.array([trace.var(f"x{i}") for i in range(eq.n_states)], dtype=object)
        values, k = {}, 0
        for name, size in sig:
            values[name] = np.array([trace.var(f"u{k + i}") for i in range(size)], dtype=object)
            k += size
        t = trace.var("t")
        env = TracedEnv(eq.unpack_any(x), values, t, eq.graph.elements)
        if eq.eliminated:
            xd = eq._trace_eliminated(x, env)[1]
        else:
            xd = eq._xdot(eq._run(env, {}, eq._comps))
        outs = []
        for i, o in enumerate(np.asarray(xd, dtype=object).reshape(-1)):
            if isinstance(o, _Tracer):
                outs.append(o)
            elif isinstance(o, int | float | np.floating) and not isinstance(o, bool):
                outs.append(float(o))
            else:
                raise NotTraceable(eq.graph.name, f"rate {i} is {o!r}, not a traced value")
        return live_lines(trace.lines, outs), outs, list(sig)

    @staticmethod
    def _signature_of_sizes(inputs: Mapping[str, int]) -> tuple:
        return tuple(sorted((str(k), int(v)) for k, v in inputs.items()))

    def source(self, inputs: Mapping[str, int] | None = None) -> str:
        """The generated module's source for these inputs (name -> size)."""
        lines, outs, sig = self.trace(inputs)
        nu = sum(s for _, s in sig)
        label = f"graph {self.equations.graph.name!r}, inputs {list(sig)}"
        return kernel_source(lines, outs, n=self.n_states, nu=nu, label=label)

    def _kernel(self, sig: tuple) -> _Kernel:
        kernel = self._kernels.get(sig)
        if kernel is None:
            start = time.perf_counter()
            lines, outs, _ = self.trace(dict(sig))
            nu = sum(s for _, s in sig)
            label = f"graph {self.equations.graph.name!r}, inputs {list(sig)}"
            source = kernel_source(lines, outs, n=self.n_states, nu=nu, label=label)
            self.trace_seconds += time.perf_counter() - start
            kernel = self._kernels[sig] = _Kernel(source, self.backend, len(lines))
        return kernel

    def compile(self, inputs: Mapping[str, int] | None = None) -> float:
        """Trace and compile the loops for these inputs (name -> size) now; the seconds
        spent (0 when done before)."""
        start = time.perf_counter()
        kernel = self._kernel(self._signature_of_sizes(inputs or {}))
        kernel.function("rhs_batch")
        kernel.function("rollout")
        return time.perf_counter() - start

    def report(self) -> dict:
        """:meth:`StateEquations.report` with ``compiled``: the backend, the traced lines of
        each input signature and the seconds spent tracing and compiling."""
        rep = self.equations.report()
        if self.equations.eliminated:
            rep["derivative_method"] = "dual numbers"
            rep["derivative_note"] = (
                "compiled: the eliminated inputs' rates by forward-mode dual numbers (exact)"
            )
        rep["compiled"] = {
            "backend": self.backend,
            "lines": {repr(list(k)): v.lines for k, v in self._kernels.items()},
            "trace_s": self.trace_seconds,
            "compile_s": sum(v.seconds for v in self._kernels.values()),
        }
        return rep

    # -- evaluation --------------------------------------------------------------------------
    def _inputs(self, u: Mapping[str, Any] | None, batch: int) -> tuple[tuple, np.ndarray]:
        """(signature, inputs (batch, nu)) of the mapping u (values (dim,) or (batch, dim))."""
        u = dict(u or {})
        arrays = {}
        for k in sorted(u):
            a = np.asarray(u[k], dtype=float)
            if a.ndim == 0:
                a = a.reshape(1)
            if a.ndim == 1:
                a = np.broadcast_to(a, (batch, a.size))
            if a.ndim != 2 or a.shape[0] != batch:
                raise InputError(f"u[{k!r}]", f"shape (dim,) or ({batch}, dim)", a.shape)
            arrays[k] = a
        sig = tuple((k, a.shape[1]) for k, a in arrays.items())
        table = (
            np.ascontiguousarray(np.concatenate(list(arrays.values()), axis=1))
            if arrays
            else np.zeros((batch, 0))
        )
        return sig, table

    def _states(self, x: Any, what: str) -> tuple[np.ndarray, bool]:
        a = np.asarray(x, dtype=float)
        n = self.n_states
        single = a.ndim == 1
        a = np.atleast_2d(a)
        if a.ndim != 2 or a.shape[1] != n:
            raise InputError(what, f"shape ({n},) or (batch, {n})", np.shape(x))
        return np.ascontiguousarray(a), single

    def rhs(self, x: Any, u: Mapping[str, Any] | None = None, t: Any = 0.0) -> np.ndarray:
        """ẋ at state x (n_states,) or a batch (batch, n_states), inputs u (name -> (dim,) or
        (batch, dim)), time t [s] (scalar or (batch,)); the shape of x.

        Raises:
            NumericalError: ẋ is not finite.
            NotTraceable: the graph does not trace.
        """
        xb, single = self._states(x, "x")
        batch = xb.shape[0]
        sig, table = self._inputs(u, batch)
        tb = np.empty(batch)
        tb[:] = np.asarray(t, dtype=float)
        out = np.empty_like(xb)
        self._kernel(sig).function("rhs_batch")(xb, table, tb, out)
        if not np.all(np.isfinite(out)):
            raise NumericalError(
                f"graph {self.equations.graph.name!r}: the compiled rates are not finite "
                "(StateEquations.rhs names the bond)",
                time_s=float(tb[0]),
                state=xb[0],
            )
        return out[0] if single else out

    def simulate(
        self,
        x0: Any,
        *,
        t_final_s: float,
        dt_s: float,
        u: Mapping[str, Any] | Callable[[float, np.ndarray], Mapping] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Fixed-step classical RK4 rollout from x0, as :meth:`StateEquations.simulate`.

        Args:
            x0: initial state (n_states,), or a batch (batch, n_states).
            t_final_s: end time [s].
            dt_s: step [s]; the last step ends exactly at t_final_s.
            u: constant inputs (name -> value, or (batch, dim) per state of a batch): the
                whole rollout runs in the kernel; or a function (t, x) -> inputs, called at
                each stage as the reference path calls it (x the step's start state), with
                the kernel's rates.

        Returns:
            (t, X): times (k+1,) [s] and states (k+1, n_states) (a batch: (batch, k+1,
            n_states)).

        Raises:
            NumericalError: a state is not finite (with the time of the first such step).
        """
        steps, h = rk4_steps(t_final_s, dt_s)
        xb, single = self._states(x0, "x0")
        batch = xb.shape[0]
        times = np.linspace(0.0, t_final_s, steps + 1)
        if callable(u):
            out = np.stack(
                [rk4_rollout(self.rhs, x, t_final_s=t_final_s, dt_s=dt_s, u=u)[1] for x in xb]
            )
        else:
            sig, table = self._inputs(u, batch)
            out = np.empty((batch, steps + 1, self.n_states))
            roll = self._kernel(sig).function("rollout")
            roll(xb, table, h, 0.5 * h, h / 6.0, steps, out)
        bad = ~np.all(np.isfinite(out), axis=2)
        if np.any(bad):
            b, k = (int(i) for i in np.argwhere(bad)[0])
            start = max(k - 1, 0)  # the step that left the finite states (x0 itself at k = 0)
            raise NumericalError(
                f"graph {self.equations.graph.name!r}: the compiled rollout's step from "
                f"t = {times[start]:.6g} s gives a state that is not finite "
                "(StateEquations.rhs there names the bond)",
                time_s=float(times[start]),
                state=out[b, start],
            )
        return times, (out[0] if single else out)
