"""Bond graphs with kinematic loops: the loop-closing joint as a Lagrange-multiplier source.

A plain bond graph of rigid bodies (the seed's Fig. 10 style: per body a 1-junction of its
centre-of-mass velocity with its translational inertia and weight, a 1-junction of its angular
velocity with its rotational inertia and an angle detector, each pin a 0-junction that adds
ω × r through an MTF modulated by the body angle) has, when its joints close a loop, one
junction whose flow is dictated twice: by the zero flow source of the last pin and by the
bodies' motion through the rest of the junction structure. SCAP then finds no causality for
a bond on the loop (:func:`four_bar` with ``closure='rigid'``: ``CausalityError: graph
'four_bar': no causality fits bond b25: B -> v_rocker``, the rocker's velocity junction
given its flow from both pins): a rigid loop is an index-3 constraint (position level),
which neither integral causality nor the elimination of derivative causality (one time
derivative of what the states give) can express.

Here the closing pin's flow source is replaced by a :class:`ConstraintSource`: an effort
source whose effort is the Lagrange multiplier λ (the constraint force, on its bond's power
convention) and which integrates its bond's flow into the constraint's gap Φ [m] (its state,
zero when the loop is closed: a flow detector whose effort is λ instead of zero). SCAP gives
it effort-out causality like any source, so the loop is no conflict; :class:`ConstrainedEquations`
then solves λ with the eliminated inertias' outputs at each evaluation, at index 1: the
constraint's flow u_c (a function of the states through the junction structure) must have
the rate

    u̇_c = −2α u_c − α² Φ    (Baumgarte, α [1/s]; α = 0: the plain acceleration-level
                              constraint, Φ then drifts with the integration error)

so that with z the stacked outputs (the eliminated inertias' efforts and the multipliers) and
u̇ = J_x(ẋ₀ + B z) + ∂u/∂t (as in :class:`~bgcrane.bondgraph.equations.StateEquations`), one
linear system (S − G J_x B) z = G (J_x ẋ₀ + ∂u/∂t) + W holds: rows of an eliminated storage
element S = 1, G = K (its inertia or compliance), W = 0; rows of a constraint S = 0, G = −1,
W = the Baumgarte target. The report says that the loop is closed by multipliers, with the
stabilisation and its rate; the drift Φ is a state, so every rollout shows it.

Also here: :func:`planar_linkage` builds such plain graphs from bodies, pins and sliders
(:class:`PlanarSlider`, a prismatic joint: a 1-D perpendicular-slide and a 1-D angle
constraint, the relative motion along the axis free and driven by a force input), and
:func:`four_bar` the planar four-bar. :mod:`bgcrane.graphs.crane_loops` builds the luffing
crane with its cylinders as barrel and rod bodies from them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bgcrane.bondgraph.arithmetic import (
    Affine,
    Dual,
    NotAffine,
    NotTraceable,
    ops_of,
    solve,
    unit_duals,
)
from bgcrane.bondgraph.causality import CausalAnalysis, assign_causality
from bgcrane.bondgraph.core import (
    MSE,
    Df,
    Element,
    Env,
    Equation,
    I,
    OneJunction,
    Se,
    Sf,
    ZeroJunction,
)
from bgcrane.bondgraph.equations import _SOLVED, Eliminated, StateEquations, _der
from bgcrane.bondgraph.graph import BondGraph
from bgcrane.bondgraph.two_ports import MTF
from bgcrane.errors import CausalityError, InputError, ModelStructureError, NumericalError

__all__ = [
    "ConstrainedEquations",
    "ConstraintSource",
    "PlanarBody",
    "PlanarPin",
    "PlanarSlider",
    "assemble_constrained",
    "four_bar",
    "planar_linkage",
]


class ConstraintSource(Element):
    """The closing joint of a kinematic loop: an effort source whose effort is the Lagrange
    multiplier λ (dim,), solved by :class:`ConstrainedEquations` so that its bond's flow
    stays zero, and which integrates that flow into its state Φ (dim,), the constraint's
    gap (the drift, zero when the loop is closed).

    Bond it where a zero flow source would close the loop (junction → source, as the seed's
    ground pin 'Sf_A'): its flow is then the velocity of the joint point [m/s] and its effort
    the force the mechanism exerts on the joint [N]; the force on the mechanism is −λ. On a
    pin between two bodies (:func:`planar_linkage`) its flow is the velocity of body a's
    point less body b's, and λ the force on body b (−λ on body a).

    Args:
        name: element name.
        dim: the constraint's dimension (2 for a planar pin).
    """

    kind = "Sλ"
    fixed_ports = {"": "f"}  # noqa: RUF012 - the class attribute causality reads

    def __init__(self, name: str, *, dim: int = 2):
        super().__init__(name)
        if not isinstance(dim, int | np.integer) or dim < 1:
            raise InputError("dim", "a positive integer", dim)
        self.ports = {"": int(dim)}
        self.state_size = int(dim)

    @property
    def dim(self) -> int:
        """Dimension of the constraint."""
        return self.ports[""]

    def causal_equations(self, graph: BondGraph, analysis: Any) -> tuple[list, list]:
        """Its effort, λ, is an unknown of the constrained solve (:class:`ConstrainedEquations`
        marks the equation like an output in derivative causality, which the solve supplies;
        StateEquations evaluating it raises CausalityError); its state's rate is its bond's
        flow."""
        (b,) = graph.bonds_of(self)
        if analysis.receives(b, self) != "f":
            raise CausalityError(f"{self.label} must receive its flow (it imposes the effort λ)")

        def unsolved(v: list, env: Env) -> np.ndarray:
            raise CausalityError(
                f"{self.label}: its effort λ is solved by ConstrainedEquations "
                "(bgcrane.bondgraph.loops.assemble_constrained), not by StateEquations"
            )

        eq = Equation(self.name, (b.index, "e"), [], unsolved)
        return [eq], [(b.index, "f")]


@dataclass
class _Constraint(Eliminated):
    """A constraint among the eliminated outputs: ``element`` is 'name.λ' (the source keeps
    its state), ``source`` the ConstraintSource's name."""

    source: str = ""


# ---------------------------------------------------------------------------------------------
# The constrained state equations
# ---------------------------------------------------------------------------------------------


class ConstrainedEquations(StateEquations):
    """The state equations of a bond graph whose kinematic loops are closed by
    :class:`ConstraintSource` elements (Lagrange multipliers), solved at index 1 with the
    outputs of the storage elements in derivative causality (module doc).

    The state is that of :class:`~bgcrane.bondgraph.equations.StateEquations` (the storage
    in integral causality and the detectors), with each constraint's gap Φ (dim,) [m] among
    them (the source's slice of ``layout``).

    Args:
        graph: the bond graph, with one ConstraintSource or more.
        analysis: its causality (from :func:`assign_causality`).
        baumgarte_rate_1_s: α [1/s] >= 0 of the stabilisation Φ̈ + 2α Φ̇ + α² Φ = 0 (critically
            damped); 0 (the default): none, the constraint holds at acceleration level only.

    Raises:
        InputError: the graph has no ConstraintSource, or α is negative.
        CausalityError, DifferentialIndexError: as StateEquations.
    """

    def __init__(
        self, graph: BondGraph, analysis: CausalAnalysis, *, baumgarte_rate_1_s: float = 0.0
    ):
        alpha = float(baumgarte_rate_1_s)
        if not (np.isfinite(alpha) and alpha >= 0.0):
            raise InputError("baumgarte_rate_1_s", "a rate >= 0 [1/s]", baumgarte_rate_1_s)
        self.baumgarte_rate_1_s = alpha
        self.sources = [e for e in graph.elements.values() if isinstance(e, ConstraintSource)]
        if not self.sources:
            raise InputError("graph", "a graph with a ConstraintSource", graph.name)
        super().__init__(graph, analysis)
        rows = np.concatenate(
            [
                np.full(d.gain.shape[0], isinstance(d, _Constraint), dtype=bool)
                for d in self.eliminated
            ]
        )
        self._constraint_rows = rows
        self._select = np.diag((~rows).astype(float))  # S: 1 for storage rows, 0 for constraints

    def _eliminate(self, graph: BondGraph, analysis: CausalAnalysis) -> list[Eliminated]:
        out = super()._eliminate(graph, analysis)
        for src in self.sources:
            (b,) = graph.bonds_of(src)
            # λ's equation becomes an output the solve supplies (before the paths of the
            # eliminated inputs are checked: one made of λ needs a second derivative)
            for i, e in enumerate(self.equations):
                if e.out == (b.index, "e"):
                    self.equations[i] = dataclasses.replace(e, derivative=True)
            out.append(
                _Constraint(
                    f"{src.name}.λ", (b.index, "f"), (b.index, "e"), -np.eye(src.dim), src.name
                )
            )
        return out

    def _eliminated_mass(self, jb: np.ndarray) -> np.ndarray:
        """S − G J_x B: the eliminated inertias' rows as in StateEquations (1 − K J_x B), a
        constraint's rows J_x B (the rate of its flow per unit multiplier)."""
        return self._select - self._gain @ jb

    def _target(self, vals: Mapping, x: np.ndarray) -> np.ndarray:
        """W (n_eliminated,): for each constraint's rows the rate its flow must have,
        −2α u_c − α² Φ; zero on the storage rows."""
        w = np.zeros(self.n_eliminated)
        alpha = self.baumgarte_rate_1_s
        if alpha == 0.0:
            return w
        states = self.unpack_any(x)
        for d, sl in zip(self.eliminated, self._z_slices, strict=True):
            if isinstance(d, _Constraint):
                w[sl] = -2.0 * alpha * np.real(vals[d.inp]) - alpha**2 * np.real(states[d.source])
        return w

    def _solve_eliminated(self, x: np.ndarray, env: Env) -> tuple[dict, np.ndarray]:
        """Every bond value and ẋ with the eliminated outputs and the multipliers solved:
        (S − G J_x B) z = G u̇₀ + W, then Newton steps on S z − G u̇(z) − W = 0 where the
        junction structure is not affine in z."""
        t = env.t
        nz = self.n_eliminated
        vals = self._run(env, self._given(np.zeros(nz)), self._comps)
        xd0 = self._xdot(vals)
        if not self._verified:
            self._verify_complex_step(x, t, xd0)
        w = self._target(vals, x)
        a = self._gain @ self._input_rate(x, t, xd0, 1.0) + w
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
                f"graph {self.graph.name!r}: the eliminated elements and constraints "
                f"{[d.element for d in self.eliminated]} have a singular matrix here (a "
                "singular position of the loop, or redundant constraints)",
                time_s=t,
                state=x,
            ) from None
        z = inv_mass @ a
        tol = _SOLVED[self._derivative_method or "complex step"]
        vals0 = vals
        r = np.zeros(nz)
        for _ in range(20):
            vals = self._run(env, self._given(z), self._z_comps, base=vals0)
            xd = self._xdot(vals)
            r = self._select @ z - self._gain @ self._input_rate(x, t, xd, 1.0) - w
            if float(np.max(np.abs(r))) <= tol * max(step, float(np.max(np.abs(z)))):
                return vals, xd
            z = z - inv_mass @ r
        raise NumericalError(
            f"graph {self.graph.name!r}: the eliminated outputs and multipliers "
            f"{[d.element for d in self.eliminated]} did not converge (residual "
            f"{float(np.max(np.abs(r))):.3g})",
            time_s=t,
            state=x,
        )

    def _target_traced(self, vals: Mapping, env: Env) -> np.ndarray:
        """W of :meth:`_target` on the compiled path's tracers."""
        w = np.zeros(self.n_eliminated, dtype=object)
        alpha = self.baumgarte_rate_1_s
        for d, sl in zip(self.eliminated, self._z_slices, strict=True):
            if isinstance(d, _Constraint) and alpha:
                w[sl] = -2.0 * alpha * vals[d.inp] - alpha**2 * env.state(d.source)
        return w

    def _trace_eliminated(self, x: np.ndarray, env: Env) -> tuple[dict, np.ndarray]:
        """:meth:`_solve_eliminated` on tracers: StateEquations' traced elimination (B and
        the rates by dual numbers) with the constraint rows and their target W."""
        nz = self.n_eliminated
        vals0 = self._run(env, self._given(np.zeros(nz)), self._comps)
        xd0 = self._xdot(vals0)
        zero = (0.0,) * nz

        def lift(a):
            return np.array(
                [v if isinstance(v, Dual) else Affine(v, zero) for v in np.asarray(a).flat],
                dtype=object,
            ).reshape(np.shape(a))

        env_z = env.derived(
            self.unpack_any(lift(x)),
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
                f"the rates are not affine in the eliminated outputs and multipliers ({exc})",
            ) from None
        xz = self._xdot(moved)
        basis = [[_der(xz[i], k) for k in range(nz)] for i in range(self.n_states)]
        xr = np.array([Dual(x[i], (xd0[i], *basis[i])) for i in range(self.n_states)], dtype=object)
        u = self._inputs_at(xr, Dual(env.t, (1.0, *zero)), like=env)
        a = self._gain @ np.array([_der(ui, 0) for ui in u], dtype=object)
        a = a + self._target_traced(vals0, env)
        jb = np.array([[_der(ui, 1 + k) for k in range(nz)] for ui in u], dtype=object)
        z = solve(self._eliminated_mass(jb), a)
        vals = self._run(env, self._given(z), self._z_comps, base=vals0)
        return vals, self._xdot(vals)

    # -- what the constraints do -------------------------------------------------------------
    def multipliers(
        self, x: Any, u: Mapping[str, Any] | None = None, t: float = 0.0
    ) -> dict[str, np.ndarray]:
        """Each ConstraintSource's λ (dim,) [N] at state x: the effort on its bond (the force
        the mechanism exerts on the joint; −λ acts on the mechanism)."""
        vals = self.evaluate(x, u, t)
        return {s.name: vals[(self.graph.bonds_of(s)[0].index, "e")].copy() for s in self.sources}

    def gaps(self, xs: Any) -> dict[str, np.ndarray]:
        """Each constraint's gap Φ [m] along states xs (k, n_states) or at one state: (k, dim)
        or (dim,)."""
        a = np.asarray(xs, dtype=float)
        return {s.name: a[..., self.layout[s.name]] for s in self.sources}

    def report(self) -> dict:
        """:meth:`StateEquations.report` with the loops: ``eliminated`` lists the storage
        elements only, ``constraints`` each ConstraintSource (``element``, ``dim``), and
        ``formulation`` / ``stabilisation`` say how the loops are closed."""
        rep = super().report()
        rep["eliminated"] = [d.element for d in self.eliminated if not isinstance(d, _Constraint)]
        rep["constraints"] = [{"element": s.name, "dim": s.dim} for s in self.sources]
        rep["formulation"] = (
            "Lagrange multipliers: each ConstraintSource's effort λ solved with the eliminated "
            "inertias' outputs so that its flow's rate is the target (index 1, constraint at "
            "acceleration level); its state is the gap Φ = ∫ flow dt"
        )
        alpha = self.baumgarte_rate_1_s
        rep["stabilisation"] = (
            f"Baumgarte, Φ̈ + 2αΦ̇ + α²Φ = 0 with α = {alpha:g} 1/s"
            if alpha
            else "none: Φ drifts with the integration error (see the gap states)"
        )
        return rep


def assemble_constrained(
    graph: BondGraph, *, baumgarte_rate_1_s: float = 0.0
) -> ConstrainedEquations:
    """SCAP on ``graph`` (its loops closed by ConstraintSources) and its constrained state
    equations (:class:`ConstrainedEquations`)."""
    return ConstrainedEquations(
        graph, assign_causality(graph), baumgarte_rate_1_s=baumgarte_rate_1_s
    )


# ---------------------------------------------------------------------------------------------
# Plain graphs of planar linkages (the seed's Fig. 10 style)
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PlanarBody:
    """A rigid body moving in the x-y plane (gravity along −y).

    Attributes:
        name: its name (the graph's elements are named after it: 'v_<name>', 'I_m_<name>', ...).
        mass_kg: m [kg].
        inertia_kg_m2: J about its centre of mass, about z [kg m²].
        points: named points relative to the centre of mass, in the body's axes at angle 0 [m].
    """

    name: str
    mass_kg: float
    inertia_kg_m2: float
    points: Mapping[str, Sequence[float]] = field(default_factory=dict)


@dataclass(frozen=True)
class PlanarPin:
    """A revolute joint: point ``point_a`` of body ``body_a`` pinned to point ``point_b`` of
    body ``body_b``, or to the ground when ``body_b`` is None.

    Attributes:
        closes_loop: the joint that closes a loop: a ConstraintSource (``closure`` of
            :func:`planar_linkage`).
    """

    name: str
    body_a: str
    point_a: str
    body_b: str | None = None
    point_b: str | None = None
    closes_loop: bool = False


@dataclass(frozen=True)
class PlanarSlider:
    """A prismatic joint: body ``body_b`` (the rod) slides on body ``body_a`` (the barrel)
    along ``axis``, its angle the same as body a's.

    Body b's point ``point_b`` moves along the line through body a's point ``point_a`` (where
    it is at stroke 0) with direction ``axis`` (body a's axes at angle 0); the stroke s [m]
    (the detector 's_<name>', ∫ ṡ dt) is how far along. Its graph (:func:`planar_linkage`):
    the 0-junction 'slide_<name>' (2,) where body a's point at distance s along the line
    (lever 'T_<name>_a' modulated by φ_a and s) meets body b's point ('T_<name>_b'), its
    third bond the 1-junction 'rel_<name>' of their relative velocity; from it the MTFs
    'T_<name>_axial' (modulus e(φ_a)ᵀ, e the axis in the world: the stroke rate ṡ, on the
    1-junction 'sdot_<name>' with the force source 'F_<name>' and the detector 's_<name>')
    and 'T_<name>_normal' (n(φ_a)ᵀ, n = e turned by +90°: the sideways slip, zero); the
    0-junction 'turn_<name>' of ω_a − ω_b (zero). When the slider closes a loop (the
    default) the slip and the turn end on the ConstraintSources 'lambda_<name>_n' and
    'lambda_<name>_w' (dim 1 each; the force on the rod is F e − λ_n n and the couple λ_w,
    their opposites on the barrel); otherwise, or with ``closure`` 'rigid', on zero flow
    sources.

    Attributes:
        name: the joint's name.
        body_a, point_a: the barrel and the point of its slide line at stroke 0.
        body_b, point_b: the rod and its point on the line.
        axis: the slide direction in body a's axes at angle 0, shape (2,) (normalised).
        force_input: the name of the input giving the force F [N] on body b along +e (−F e on
            body a; the cylinder pushing apart: F > 0); None: no force (F = 0).
        closes_loop: the slider closes a loop (its two constraints by multipliers).
    """

    name: str
    body_a: str
    point_a: str
    body_b: str
    point_b: str
    axis: Sequence[float] = (1.0, 0.0)
    force_input: str | None = None
    closes_loop: bool = True


_JROT = np.array([[0.0, -1.0], [1.0, 0.0]])


def _rotation(phi: Any) -> np.ndarray:
    ops = ops_of(phi)
    c, s = ops.cos(phi), ops.sin(phi)
    return np.array([[c, -s], [s, c]])


def _sliding_lever(r: np.ndarray, axis: np.ndarray, phi_name: str, stroke_name: str):
    """The modulus (2, 1) of ω ↦ ω × R(φ)(r + s e₀): the velocity of the barrel's point
    where the rod's point is, at stroke s [m per rad/s]."""

    def modulus(env: Env) -> np.ndarray:
        phi = env.displacement(phi_name)[0]
        s = env.displacement(stroke_name)[0]
        arm = np.array([r[0] + s * axis[0], r[1] + s * axis[1]])  # componentwise: tracers
        return (_JROT @ _rotation(phi) @ arm)[:, None]

    return modulus


def _slide_direction(axis: np.ndarray, phi_name: str, *, normal: bool):
    """The modulus (1, 2) v ↦ e(φ)·v (or n(φ)·v): a velocity's component along the slide
    (or across it)."""
    local = _JROT @ axis if normal else axis

    def modulus(env: Env) -> np.ndarray:
        phi = env.displacement(phi_name)[0]
        return (_rotation(phi) @ local)[None, :]

    return modulus


def _add_slider(g: BondGraph, sl: PlanarSlider, ra: np.ndarray, rb: np.ndarray,
                x0: float, *, closed: bool) -> None:  # fmt: skip
    """The slider's elements and bonds (:class:`PlanarSlider`)."""
    axis = np.asarray(sl.axis, dtype=float).reshape(2)
    norm = float(np.linalg.norm(axis))
    if not (np.isfinite(norm) and norm > 0.0):
        raise InputError(f"slider {sl.name}: axis", "a non-zero direction (2,)", sl.axis)
    axis = axis / norm
    n, phi_a = sl.name, f"phi_{sl.body_a}"
    stroke = f"s_{n}"
    z = g.add(ZeroJunction(f"slide_{n}"), at=(x0, 2.5))
    ta = g.add(MTF(f"T_{n}_a", _sliding_lever(ra, axis, phi_a, stroke), dims=(1, 2)))
    tb = g.add(MTF(f"T_{n}_b", _lever(rb, f"phi_{sl.body_b}"), dims=(1, 2)))
    g.connect(g.elements[f"v_{sl.body_a}"], z)
    g.connect(g.elements[f"w_{sl.body_a}"], (ta, "a"))
    g.connect((ta, "b"), z)
    g.connect(z, g.elements[f"v_{sl.body_b}"])
    g.connect(z, (tb, "b"))
    g.connect((tb, "a"), g.elements[f"w_{sl.body_b}"])
    rel = g.add(OneJunction(f"rel_{n}"), at=(x0, 4.0))
    g.connect(rel, z)
    axial = g.add(MTF(f"T_{n}_axial", _slide_direction(axis, phi_a, normal=False), dims=(2, 1)))
    normal = g.add(MTF(f"T_{n}_normal", _slide_direction(axis, phi_a, normal=True), dims=(2, 1)))
    sdot = g.add(OneJunction(f"sdot_{n}"), at=(x0 - 1.0, 5.5))
    if sl.force_input is None:
        force: Element = Se(f"F_{n}", 0.0)
    else:
        key = sl.force_input
        force = MSE(f"F_{n}", lambda env: env.input(key))
    g.connect(g.add(force, at=(x0 - 2.0, 6.5)), sdot)
    g.connect(sdot, g.add(Df(stroke), at=(x0 - 2.0, 4.5)))
    g.connect(sdot, (axial, "b"))
    g.connect((axial, "a"), rel)
    g.connect(rel, (normal, "a"))
    turn = g.add(ZeroJunction(f"turn_{n}"), at=(x0 + 1.0, -2.0))
    g.connect(g.elements[f"w_{sl.body_a}"], turn)
    g.connect(turn, g.elements[f"w_{sl.body_b}"])
    ends = []
    for suffix in ("n", "w"):
        if closed:
            ends.append(ConstraintSource(f"lambda_{n}_{suffix}", dim=1))
        else:
            ends.append(Sf(f"Sf_{n}_{suffix}", [0.0]))
    g.connect((normal, "b"), g.add(ends[0], at=(x0 + 1.0, 5.5)))
    g.connect(turn, g.add(ends[1], at=(x0 + 2.0, -3.0)))


def _lever(r: np.ndarray, phi_name: str):
    """The modulus (2, 1) of ω ↦ ω × (R(φ) r): the velocity of a body point [m/s per rad/s]."""

    def modulus(env: Env) -> np.ndarray:
        phi = env.displacement(phi_name)[0]
        ops = ops_of(phi)
        c, s = ops.cos(phi), ops.sin(phi)
        rot = np.array([[c, -s], [s, c]])
        return (_JROT @ rot @ r)[:, None]

    return modulus


def planar_linkage(
    name: str,
    bodies: Sequence[PlanarBody],
    pins: Sequence[PlanarPin | PlanarSlider],
    *,
    gravity_m_s2: float = 9.81,
    closure: str = "multiplier",
    description: str = "",
) -> BondGraph:
    """The plain bond graph of a planar linkage of rigid bodies and pins (seed Fig. 10 style).

    Per body b: the 1-junction 'v_b' (centre-of-mass velocity (2,)) with 'I_m_b' (m·1) and the
    weight 'Se_g_b' (0, −m g); the 1-junction 'w_b' (angular velocity) with 'I_J_b' (J) and
    the detector 'phi_b' (the body angle φ [rad], which modulates the levers). Per pin p: a
    0-junction 'p' (the joint force, common effort) into which body a's point velocity
    v_a + ω_a × R(φ_a) r_a flows (through the MTF 'T_p_a') and out of which body b's flows
    (through 'T_p_b'); a ground pin ends on the zero flow source 'Sf_p' — or, when it
    closes a loop and ``closure`` is 'multiplier', on the :class:`ConstraintSource`
    'lambda_p' (a pin between two bodies that closes a loop likewise gets one on its
    junction, its flow the points' relative velocity). With ``closure`` 'rigid' the closing
    pin is drawn as the others (the plain graph of the seed's style), which SCAP and the
    assembly refuse (a rigid loop: index 3). A :class:`PlanarSlider` among the pins adds its
    prismatic joint's elements (its doc); its force input, if any, is an input of the graph.

    Args:
        name: the graph's name.
        bodies: the bodies.
        pins: the joints (pins and sliders); those with ``closes_loop`` close the loops.
        gravity_m_s2: g [m/s²] along −y.
        closure: 'multiplier' or 'rigid'.
        description: one line for reports.

    Raises:
        InputError: an unknown closure, body or point.
    """
    if closure not in ("multiplier", "rigid"):
        raise InputError("closure", "'multiplier' or 'rigid'", closure)
    g = BondGraph(name, description=description)
    by_name = {b.name: b for b in bodies}
    for k, body in enumerate(bodies):
        x0 = 8.0 * k
        v = g.add(OneJunction(f"v_{body.name}"), at=(x0, 0.0))
        w = g.add(OneJunction(f"w_{body.name}"), at=(x0, -4.0))
        g.connect(v, g.add(I(f"I_m_{body.name}", body.mass_kg, dim=2), at=(x0 - 2.0, 1.0)))
        weight = [0.0, -body.mass_kg * float(gravity_m_s2)]
        g.connect(g.add(Se(f"Se_g_{body.name}", weight), at=(x0 - 2.0, -1.0)), v)
        g.connect(w, g.add(I(f"I_J_{body.name}", body.inertia_kg_m2), at=(x0 - 2.0, -3.3)))
        g.connect(w, g.add(Df(f"phi_{body.name}"), at=(x0 - 2.0, -4.7)))

    def point(body_name: str | None, point_name: str | None, pin: str) -> np.ndarray:
        body = by_name.get(body_name)
        if body is None:
            raise InputError(f"pin {pin}", f"a body among {sorted(by_name)}", body_name)
        if point_name not in body.points:
            raise InputError(
                f"pin {pin}", f"a point of {body_name} among {sorted(body.points)}", point_name
            )
        return np.asarray(body.points[point_name], dtype=float).reshape(2)

    for k, pin in enumerate(pins):
        x0 = 8.0 * k + 4.0
        if isinstance(pin, PlanarSlider):
            ra = point(pin.body_a, pin.point_a, pin.name)
            rb = point(pin.body_b, pin.point_b, pin.name)
            closed = pin.closes_loop and closure == "multiplier"
            _add_slider(g, pin, ra, rb, x0, closed=closed)
            continue
        z = g.add(ZeroJunction(pin.name), at=(x0, 2.5))
        ra = point(pin.body_a, pin.point_a, pin.name)
        ta = g.add(MTF(f"T_{pin.name}_a", _lever(ra, f"phi_{pin.body_a}"), dims=(1, 2)))
        g.connect(g.elements[f"v_{pin.body_a}"], z)
        g.connect(g.elements[f"w_{pin.body_a}"], (ta, "a"))
        g.connect((ta, "b"), z)
        if pin.body_b is not None:
            rb = point(pin.body_b, pin.point_b, pin.name)
            tb = g.add(MTF(f"T_{pin.name}_b", _lever(rb, f"phi_{pin.body_b}"), dims=(1, 2)))
            g.connect(z, g.elements[f"v_{pin.body_b}"])
            g.connect(z, (tb, "b"))
            g.connect((tb, "a"), g.elements[f"w_{pin.body_b}"])
            if pin.closes_loop and closure == "multiplier":
                g.connect(z, g.add(ConstraintSource(f"lambda_{pin.name}"), at=(x0, 4.5)))
        elif pin.closes_loop and closure == "multiplier":
            g.connect(z, g.add(ConstraintSource(f"lambda_{pin.name}"), at=(x0, 4.5)))
        else:
            g.connect(z, g.add(Sf(f"Sf_{pin.name}", [0.0, 0.0]), at=(x0, 4.5)))
    if closure == "multiplier" and not any(p.closes_loop for p in pins):
        raise ModelStructureError(name, "no pin closes a loop (closes_loop=True)")
    return g


def four_bar(
    lengths_m: Sequence[float] = (0.3, 1.0, 0.8, 1.0),
    masses_kg: Sequence[float] = (1.0, 2.0, 1.5),
    *,
    gravity_m_s2: float = 9.81,
    closure: str = "multiplier",
    closing_pin: str = "D",
) -> BondGraph:
    """The planar four-bar as a plain bond graph (:func:`planar_linkage`): ground pivots O at
    the origin and D at (d, 0); the crank 'crank' (length l₁) pinned at O (pin 'O'), the
    coupler 'coupler' (l₂) pinned to the crank's end (pin 'A'), the rocker 'rocker' (l₃)
    pinned to the coupler's end (pin 'B') and, closing the loop, to D (pin 'D'). The bars are
    uniform (centre of mass at mid-length, J = m l²/12); each body's angle 0 is along +x,
    points 'start' and 'end' at ∓l/2 along it (the rocker's 'start' at D, its 'end' at B).

    Args:
        lengths_m: (l₁, l₂, l₃, d) [m].
        masses_kg: (m₁, m₂, m₃) [kg].
        gravity_m_s2: g [m/s²] along −y.
        closure: 'multiplier' (the closing pin a ConstraintSource) or 'rigid' (drawn as the
            other pins: the seed's style, refused).
        closing_pin: 'D' (the rocker's ground pin, the default: λ is the force of the rocker
            on the ground) or 'B' (the coupler-rocker pin: λ is the force of the coupler on
            the rocker, its flow the relative velocity of the two bars' points).
    """
    if closing_pin not in ("B", "D"):
        raise InputError("closing_pin", "'B' or 'D'", closing_pin)
    l1, l2, l3, _ = (float(v) for v in lengths_m)
    bodies = [
        PlanarBody(
            n, float(m), float(m) * ell**2 / 12.0, {"start": (-ell / 2, 0.0), "end": (ell / 2, 0.0)}
        )
        for n, m, ell in zip(("crank", "coupler", "rocker"), masses_kg, (l1, l2, l3), strict=True)
    ]
    pins = [
        PlanarPin("O", "crank", "start"),
        PlanarPin("A", "crank", "end", "coupler", "start"),
        PlanarPin("B", "coupler", "end", "rocker", "end", closes_loop=closing_pin == "B"),
        PlanarPin("D", "rocker", "start", closes_loop=closing_pin == "D"),
    ]
    return planar_linkage(
        "four_bar",
        bodies,
        pins,
        gravity_m_s2=gravity_m_s2,
        closure=closure,
        description=f"planar four-bar, plain graph (seed Fig. 10 style), pin {closing_pin} closing "
        "the loop",
    )
