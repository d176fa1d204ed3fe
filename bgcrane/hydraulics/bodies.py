"""The hydraulic drive acting between barrel and rod (issue 39, item 3): the crane of
:class:`bgcrane.hydraulics.plants.HydraulicCrane` with its cylinders as bodies.

:class:`bgcrane.hydraulics.plants.HydraulicCrane` treats the cylinders as massless modulated
transformers (seed section 6): the piston positions come from the triangles,
s = L(θ) − L_retracted, and the forces enter as τ = T(θ) F. Here the mechanics are those of
``models/mjcf/crane_cylinders.xml`` read by :class:`bgcrane.rigid.loops.LoopModel` (each cylinder a
barrel hinged at its base mount and a rod on a slide joint ``<cyl>_stroke`` in it, the rod's
end pinned to the rod mount), reduced to the crane's joints by the null space of the closure
Jacobian as :class:`bgcrane.hydraulics.cylinder_study.LoopCrane` does it (ẋ = T q̇, ẍ = T q̈ + b,
tree M and h linear in the cylinder mass scale s):

* the circuit's cylinder forces F (:meth:`bgcrane.hydraulics.circuit.Circuit.evaluate`: p_A A_A −
  p_B A_B − friction − end stops) act on the slide joints, the file's motors, so the joints
  receive Tᵀ S F (S the motors' columns of the tree) instead of the triangles' T(θ) F;
* the piston position and rate are read from the slide: s = x_stroke + (L₀ − L_retracted)
  with L₀ the pin-to-pin length at the file's qpos = 0, ṡ = ẋ_stroke (= (T q̇)_stroke);
* the wire and the payload are :class:`bgcrane.crane.system.CraneSystem`'s own: CraneSystem
  is given :class:`ReducedLoopModel`, a stand-in for :class:`bgcrane.Model` whose
  ``mass_matrix``, ``nonlinear_effects`` and ``potential_energy`` are the reduced loop
  crane's (its general, ``dynamics="model"`` path: tip by the crane's kinematics, wire,
  payload, ``solve``), and :class:`LoopCraneSystem` overrides only ``transformer`` (the map
  of the efforts, Tᵀ S) and ``actuator_lengths`` (the slides' pin-to-pin lengths).

At s = 0 the reduced M and h are the crane's exactly (the tree's M has zero cylinder rows and
columns there, and T is the identity on the crane's rows), Tᵀ S equals T(θ) and the slide's
s the triangle's to round-off: the plant is :class:`HydraulicCrane` to round-off, which
:func:`hydraulic_lift_study` measures on the whole lift.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from bgcrane.control.lift import HYDRAULIC_DURATION_S, HYDRAULIC_START, hydraulic_lift_commands
from bgcrane.crane.cylinder_bodies import CylinderTree, crane_cylinders_path
from bgcrane.crane.system import CraneSystem, ScalarCraneTerms
from bgcrane.errors import InputError
from bgcrane.hydraulics.loader import load_hydraulics
from bgcrane.hydraulics.parameters import Hydraulics
from bgcrane.hydraulics.plants import HydraulicCrane
from bgcrane.hydraulics.solve import simulate
from bgcrane.io.equipment import Equipment, load_equipment
from bgcrane.numerics.codegen import Var
from bgcrane.paths import data_path
from bgcrane.rigid.loops import LoopModel
from bgcrane.rigid.model import Model, load_model

__all__ = [
    "HydraulicBodyCrane",
    "LiftComparison",
    "LoopCraneSystem",
    "ReducedLoopModel",
    "holding_pressures_pa",
    "hydraulic_lift_study",
]


class ReducedLoopModel:
    """The crane with its cylinder bodies (masses × s) in the crane's three joints, standing
    in for the :class:`bgcrane.Model` that :class:`bgcrane.crane.system.CraneSystem` reads.

    M_red = Tᵀ M T, h_red = Tᵀ (M b + h), V = V_crane + s (V_tree − V_crane), with
    M = E M_c Eᵀ + s (M₁ − E M_c Eᵀ) and h likewise: M_c, h_c, V_crane the crane's closed form
    (the terms :class:`HydraulicCrane` uses), M₁, h₁, V_tree the loop model's tree at s = 1
    (compiled kernels of its :class:`bgcrane.Model`), E the embedding of the crane's joints
    in the tree, T = [I; −G_y⁺ G_q] and b = [0; G_y⁺ γ] from the loop model's G and γ.
    Kinematics (``point_position``, ``point_jacobian``, ``chain``) are the crane's.

    Args:
        mass_scale: s >= 0 on the barrels' and rods' masses and inertias.
        crane: the crane (:class:`bgcrane.Model` of crane.urdf; None: read it).
        equipment: the equipment (None: read it).
        loop: the loop model of crane_cylinders.xml at s = 1 (None: read it).
        tree: the file's joint map (None: build it).

    Attributes:
        s, crane, equipment, loop, tree; chain, name, joint_names, dof, gravity_m_s2 (the
        crane's); stroke_index (the slides' tree indices, equipment order);
        stroke_offset_m: L₀ − L_retracted per cylinder [m], shape (ncyl,).
    """

    def __init__(
        self,
        mass_scale: float,
        *,
        crane: Model | None = None,
        equipment: Equipment | None = None,
        loop: LoopModel | None = None,
        tree: CylinderTree | None = None,
        hydraulics: Hydraulics | None = None,
    ):
        if not (math.isfinite(mass_scale) and mass_scale >= 0.0):
            raise InputError("mass_scale", "a finite number >= 0", mass_scale)
        self.s = float(mass_scale)
        self.crane = load_model(data_path("urdf", "crane.urdf")) if crane is None else crane
        self.equipment = load_equipment() if equipment is None else equipment
        self.loop = LoopModel.from_mjcf(crane_cylinders_path()) if loop is None else loop
        self.tree = CylinderTree(equipment=self.equipment) if tree is None else tree
        if tuple(self.tree.names) != tuple(self.loop.joint_names):
            raise InputError("loop", f"the joints {self.tree.names}", self.loop.joint_names)
        if not np.array_equal(self.loop.model.gravity_m_s2, self.crane.gravity_m_s2):
            raise InputError("loop", "the crane's gravity", self.loop.model.gravity_m_s2)
        self.chain = self.crane.chain
        self.name = self.crane.name
        self.joint_names = self.crane.joint_names
        self.dof = self.crane.dof
        self.gravity_m_s2 = self.crane.gravity_m_s2
        self._terms = ScalarCraneTerms(self.crane)
        nx = self.loop.n
        self._crane = np.asarray(self.tree.crane_index)
        self._cyl = np.setdiff1d(np.arange(nx), self._crane)
        self.stroke_index = np.asarray(self.tree.stroke_index)
        # The slides' motors: the file's <motor joint="<cyl>_stroke" gear=...>, each a column
        # of S (gear × unit vector on its slide), in the equipment's order; the slew's is a
        # unit torque on the slew joint (the file's slew_motor).
        slew = self.crane.joint_names.index(self.equipment.slew_motor.joint)
        self.actuation = np.zeros((nx, 1 + len(self.stroke_index)))
        self.actuation[self._crane[slew], 0] = 1.0
        gears = {m.joint: m.gear for m in self.loop.motors}
        for k, j in enumerate(self.stroke_index):
            if int(j) not in gears:
                raise InputError("loop", f"a motor on {self.tree.names[j]}", sorted(gears))
            self.actuation[j, 1 + k] = gears[int(j)]
        if hydraulics is None:
            hydraulics = load_hydraulics(equipment=self.equipment)
        self.stroke_offset_m = np.array(
            [
                b.length0_m - hydraulics.cylinders[b.cylinder.name].retracted_length_m
                for b in self.tree.bodies
            ]
        )
        self._kin = self.loop.model.kernels()
        self._at_q: tuple | None = None
        self._at_qv: tuple | None = None

    # ------------------------------------------------------------------ the reduction
    def _position_terms(self, q):
        """(x, T, Tᵀ S, M_red and the tree's M, M_c), cached for the last q."""
        q = np.asarray(q, dtype=float)
        key = q.tobytes()
        if self._at_q is not None and self._at_q[0] == key:
            return self._at_q[1]
        x = self.tree.qpos(q)
        g = self.loop.jacobian(x)
        t = np.zeros((self.loop.n, self.dof))
        t[self._crane] = np.eye(self.dof)
        gy_pinv = np.linalg.pinv(g[:, self._cyl])
        t[self._cyl] = -gy_pinv @ g[:, self._crane]
        m_c, _, v_c = self._terms.terms(q, np.zeros(self.dof))
        m = np.zeros((self.loop.n, self.loop.n))
        m[np.ix_(self._crane, self._crane)] = m_c
        if self.s != 0.0:
            m1 = self._kin.mass_matrix(x[None])[0]
            m = m + self.s * (m1 - m)
        out = {
            "x": x,
            "t": t,
            "gy_pinv": gy_pinv,
            "m": m,
            "m_c": m_c,
            "v_c": float(v_c),
            "m_red": t.T @ m @ t,
            "b_map": t.T @ self.actuation,
        }
        self._at_q = (key, out)
        return out

    def _velocity_terms(self, q, v):
        """(ẋ, b, h_red), cached for the last (q, v)."""
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        key = q.tobytes() + v.tobytes()
        if self._at_qv is not None and self._at_qv[0] == key:
            return self._at_qv[1]
        p = self._position_terms(q)
        x, t = p["x"], p["t"]
        xdot = t @ v
        b = np.zeros(self.loop.n)
        b[self._cyl] = p["gy_pinv"] @ self.loop.gamma(x, xdot)
        _, h_c, _ = self._terms.terms(q, v)
        h = np.zeros(self.loop.n)
        h[self._crane] = h_c
        if self.s != 0.0:
            h1 = self._kin.nonlinear_effects(x[None], xdot[None])[0]
            h = h + self.s * (h1 - h)
        out = {"xdot": xdot, "b": b, "h_red": t.T @ (p["m"] @ b + h)}
        self._at_qv = (key, out)
        return out

    def tree_state(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        """The closed tree's (x, ẋ) at crane state (q [rad], q̇ [rad/s]), shapes (nx,)."""
        return self._position_terms(q)["x"].copy(), self._velocity_terms(q, v)["xdot"].copy()

    def effort_map(self, q) -> np.ndarray:
        """Tᵀ S at q [rad]: joint torques from (slew torque [N m], slide forces [N]), shape
        (n, 1 + ncyl)."""
        return self._position_terms(q)["b_map"].copy()

    def pistons(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        """Piston positions s [m] and rates ṡ [m/s] read from the slides at crane state
        (q, q̇): s = x_stroke + L₀ − L_retracted, ṡ = ẋ_stroke; shapes (ncyl,)."""
        x = self._position_terms(q)["x"]
        xdot = self._velocity_terms(q, v)["xdot"]
        return x[self.stroke_index] + self.stroke_offset_m, xdot[self.stroke_index]

    def slide_lengths(self, q) -> np.ndarray:
        """The cylinders' pin-to-pin lengths L₀ + x_stroke [m] at q, shape (ncyl,)."""
        x = self._position_terms(q)["x"]
        return x[self.stroke_index] + np.array([b.length0_m for b in self.tree.bodies])

    # ------------------------------------------------------------------ the Model methods
    def mass_matrix(self, q) -> np.ndarray:
        """Tᵀ M T [kg m²] at q [rad] (3,), shape (3, 3)."""
        return self._position_terms(q)["m_red"].copy()

    def nonlinear_effects(self, q, v) -> np.ndarray:
        """Tᵀ (M b + h) [N m] at (q [rad], q̇ [rad/s]), shape (3,)."""
        return self._velocity_terms(q, v)["h_red"].copy()

    def potential_energy(self, q) -> float:
        """V_crane + s (V_tree − V_crane) [J] (gravity, Pinocchio's zero) at q [rad]."""
        p = self._position_terms(q)
        if self.s == 0.0:
            return p["v_c"]
        if "v_tree" not in p:  # the loop model's energy at rest: its gravity (no springs)
            p["v_tree"] = self.loop.energy(p["x"], np.zeros(self.loop.n))
        return p["v_c"] + self.s * (p["v_tree"] - p["v_c"])

    def point_position(self, q, link: str, point_m=(0.0, 0.0, 0.0)) -> np.ndarray:
        """The crane's :meth:`bgcrane.Model.point_position`."""
        return self.crane.point_position(q, link, point_m)

    def point_jacobian(self, q, link: str, point_m=(0.0, 0.0, 0.0)) -> np.ndarray:
        """The crane's :meth:`bgcrane.Model.point_jacobian`."""
        return self.crane.point_jacobian(q, link, point_m)


class LoopCraneSystem(CraneSystem):
    """:class:`bgcrane.crane.system.CraneSystem` on a :class:`ReducedLoopModel`: its wire,
    payload and dynamics as they are (``dynamics="model"``), the efforts mapped by the loop's
    Tᵀ S (the slew torque on its joint, the cylinder forces on the slides).

    Args:
        reduced: the reduced loop crane.
        wire_semantics, damping_n_m_s: as CraneSystem's.
    """

    def __init__(self, reduced: ReducedLoopModel, *, wire_semantics="physical", damping_n_m_s=None):
        super().__init__(
            reduced,
            reduced.equipment,
            wire_semantics=wire_semantics,
            damping_n_m_s=damping_n_m_s,
            dynamics="model",
        )
        self.reduced = reduced
        # The sheave by CraneSystem's own closed form (crane kinematics: the cylinders do not
        # move it), as HydraulicCrane's CraneSystem has it; the dynamics stay the model's.
        self._tip = self._closed_form_tip()

    def transformer(self, theta: np.ndarray) -> np.ndarray:
        """Tᵀ S at θ, shape (3, 3): joint torques from (slew torque, slide forces)."""
        return self.reduced.effort_map(np.asarray(theta, float)[:3])

    def actuator_lengths(self, q: np.ndarray) -> np.ndarray:
        """(slew angle [rad], slides' pin-to-pin lengths [m]), shape (3,) or (b, 3)."""
        q = np.asarray(q, float)
        if q.ndim == 2:
            return np.array([self.actuator_lengths(row) for row in q])
        return np.r_[q[self._motor_joint], self.reduced.slide_lengths(q[:3])]


class HydraulicBodyCrane(HydraulicCrane):
    """:class:`bgcrane.hydraulics.plants.HydraulicCrane` with the cylinders as barrel and rod
    bodies: the same state X = (q (6), v (6), circuit), the same circuit, the mechanics of
    :class:`LoopCraneSystem`, the pistons read from the slides.

    Args:
        mass_scale: s on the cylinders' masses (1: the equipment's steel, 0: massless).
        hydraulics: the circuit's parameters (default
        :func:`bgcrane.hydraulics.loader.load_hydraulics`). wire_semantics: the wire's law (default
        ``"physical"``, as ``crane_hydraulic_lift``). reduced: a :class:`ReducedLoopModel` to use
        (its mass scale wins).
    """

    def __init__(
        self,
        mass_scale: float = 1.0,
        *,
        hydraulics: Hydraulics | None = None,
        wire_semantics: str = "physical",
        reduced: ReducedLoopModel | None = None,
    ):
        if reduced is None:
            reduced = ReducedLoopModel(mass_scale, hydraulics=hydraulics)
        self.reduced = reduced
        super().__init__(LoopCraneSystem(reduced, wire_semantics=wire_semantics), hydraulics)

    def pistons(self, q, v) -> tuple[list[float], list[float]]:
        """Piston positions s [m] and rates ṡ [m/s] from the slide joints at (q, v).

        Raises:
            InputError: for the code generator's tracers: the loop reduction runs on numpy
                only, so :func:`bgcrane.hydraulics.kernel.simulate` falls back to the Python
                reference (``"auto"``) or refuses (``"compiled"``) instead of tracing the
                massless crane's mechanics.
        """
        if any(isinstance(x, Var) for x in (*q, *v)):
            raise InputError("plant", "a plant that traces (HydraulicBodyCrane is numpy)", "Var")
        s, sd = self.reduced.pistons(np.asarray(q, float)[:3], np.asarray(v, float)[:3])
        return [float(x) for x in s], [float(x) for x in sd]

    def triangle_pistons(self, q, v) -> tuple[list[float], list[float]]:
        """:class:`HydraulicCrane`'s pistons (the triangles), for comparison."""
        return HydraulicCrane.pistons(self, q, v)


def holding_pressures_pa(plant: HydraulicCrane, theta) -> dict[str, float]:
    """Each cylinder's piston-side pressure [Pa] holding the crane at rest at θ (3,) [rad]
    with the payload hanging still (:meth:`HydraulicCrane.holding_state`)."""
    x = plant.holding_state(theta)
    s = plant.piston_positions(x)
    p = plant.circuit.pressures(x[12:], s)
    return {c.name: float(p[f"{c.name}.A"]) for c in plant.circuit.cylinders}


@dataclass(frozen=True)
class LiftComparison:
    """The hydraulic lift with the cylinders as bodies (s = 1 and s = 0) against
    :class:`HydraulicCrane`, one integrator (:func:`bgcrane.hydraulics.solve.simulate`, Radau).

    Attributes:
        duration_s, rtol: the run's. runs: ``"mtf"``, ``"s0"``, ``"s1"``: each the output of
            :func:`bgcrane.hydraulics.solve.simulate`. wall_s: the wall time of each run [s].
        tip_m: the sheave's world position along each run [m], shape (k, 3) per key.
    """

    duration_s: float
    rtol: float
    runs: dict
    wall_s: dict
    tip_m: dict

    def difference(self, a: str, b: str) -> dict[str, float]:
        """Largest differences between runs a and b: ``joint_rad`` (crane joints),
        ``tip_m`` (sheave distance), ``payload_m``, ``pressure_pa`` (any chamber, the
        cylinders' A and B), ``force_n`` (cylinder forces)."""
        ra, rb = self.runs[a], self.runs[b]
        dq = np.abs(ra["x"][:, :3] - rb["x"][:, :3])
        dp = 0.0
        for key in ra:
            if key.startswith("pressure.") and key.endswith((".A", ".B")):
                dp = max(dp, float(np.max(np.abs(ra[key] - rb[key]))))
        return {
            "joint_rad": float(np.max(dq)),
            "tip_m": float(np.max(np.linalg.norm(self.tip_m[a] - self.tip_m[b], axis=1))),
            "payload_m": float(np.max(np.linalg.norm(ra["x"][:, 3:6] - rb["x"][:, 3:6], axis=1))),
            "pressure_pa": dp,
            "force_n": float(np.max(np.abs(ra["efforts"][:, 1:] - rb["efforts"][:, 1:]))),
        }


def hydraulic_lift_study(
    duration_s: float = HYDRAULIC_DURATION_S,
    *,
    rtol: float = 1e-7,
    samples: int | None = None,
    scales=(0.0, 1.0),
    with_mtf: bool = True,
) -> LiftComparison:
    """The ``crane_hydraulic_lift`` scenario's commands from its start (the crane held by its
    oil at :data:`bgcrane.control.lift.HYDRAULIC_START`, the pump at its compensator pressure),
    for ``duration_s``, with :class:`HydraulicBodyCrane` at each mass scale and (``with_mtf``)
    :class:`HydraulicCrane`; each by :func:`bgcrane.hydraulics.solve.simulate` (Radau, ``rtol``),
    sampled every 10 ms unless ``samples`` is given. Each plant starts from its own holding
    state (the same θ; at s = 1 the piston sides hold the cylinders' weight too)."""
    samples = round(duration_s / 0.01) + 1 if samples is None else int(samples)
    loop = LoopModel.from_mjcf(crane_cylinders_path())
    crane = load_model(data_path("urdf", "crane.urdf"))
    eq = load_equipment()
    tree = CylinderTree(equipment=eq)
    plants = {}
    if with_mtf:
        plants["mtf"] = HydraulicCrane(CraneSystem(crane, eq, wire_semantics="physical"))
    for s in scales:
        red = ReducedLoopModel(s, crane=crane, equipment=eq, loop=loop, tree=tree)
        plants[f"s{s:g}"] = HydraulicBodyCrane(reduced=red)
    runs, wall, tips = {}, {}, {}
    wire = eq.wire
    for key, plant in plants.items():
        x0 = plant.holding_state(
            HYDRAULIC_START, supply_pa=plant.hydraulics.pump.compensator_pressure_pa
        )
        start = time.perf_counter()
        run = simulate(plant, x0, hydraulic_lift_commands, duration_s, samples=samples, rtol=rtol)
        wall[key] = time.perf_counter() - start
        runs[key] = run
        tips[key] = crane.point_position(run["x"][:, :3], wire.link, wire.point_m)
    return LiftComparison(float(duration_s), float(rtol), runs, wall, tips)
