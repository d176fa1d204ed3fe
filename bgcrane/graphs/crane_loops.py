"""The luffing crane with its hydraulic cylinders as bodies: a plain bond graph (the seed's
Fig. 10 style) with its two kinematic loops closed by Lagrange multipliers.

The mechanism is that of ``models/mjcf/crane_cylinders.xml`` (:mod:`bgcrane.crane.cylinder_bodies`):
the crane's boom and jib from ``models/urdf/crane.urdf`` (:func:`bgcrane.io.urdf.load_chain`),
each cylinder of ``models/crane_equipment.toml`` (:func:`bgcrane.io.equipment.load_equipment`) a
barrel hinged at its base mount and a rod sliding in it, pinned at the rod mount. In the graph
(:func:`bgcrane.bondgraph.loops.planar_linkage`) the six bodies (boom, jib, each cylinder's
barrel and rod) are planar bodies, the luff and knuckle pins, the barrels' hinges and the rods'
pins are pins of the tree, and each cylinder's barrel-rod joint is a
:class:`~bgcrane.bondgraph.loops.PlanarSlider` that closes its loop: its sideways slip and
its relative turn are two 1-D ConstraintSources, and the cylinder force, an input, acts
between barrel and rod on the slide's relative-velocity bond.

Why the slider closes the loop and not the rod pin (the MJCF's ``<connect>``): as a tree
joint the slider's axial freedom would have no storage of its own (the rod's translational
inertia is one 2-D element whose velocity is dictated across the axis), and its zero
sideways slip would have to be fed backwards through the (1, 2) projection on the slide's
normal: SCAP refuses it (``closure='rigid'``: ``CausalityError: ... Sf:Sf_boom_cylinder_n:
MTF:T_boom_cylinder_normal: this causality needs the inverse of its modulus``); closed by
multipliers, the tree is the bodies' rotations
(each an integral-causality rotational inertia) and every translational inertia is in
derivative causality, as in the seed's Fig. 10 arm. The rod pin's force, the MJCF's closure
force, is the effort of the pin's 0-junction (:meth:`CraneLoops.pin_force`).

Why the slew is locked: the graph's bodies are planar, each with one angle φ = ∫ω dt (its
detector) that modulates its levers. That integral is the body's orientation only while
every rotation is about one fixed axis (rotations about one axis commute). A slewing crane
turns its boom about the vertical slew axis and the horizontal luff axis at once; the
integral of a spatial angular velocity is then no orientation (the attitude depends on the
path, not on ∫ω), so spatial bodies need orientation states (a rotation matrix or a
quaternion with its kinematic equation) and the gyroscopic terms ω × Jω, which these bodies
do not have. With the slew at rest (slew rate 0) the motion stays in the vertical plane of
the jib: every body's centre of mass lies in that plane and its normal is a principal axis
of every body, so nothing drives the slew (its acceleration in the spatial model is zero:
tests/test_bondgraph_crane_loops.py checks it) and the planar graph is the spatial
mechanism's dynamics on that plane, not an approximation. The plane is the x-z plane of
crane.urdf at slew 0: the graph's x is the world x, its y the world z (gravity along −y).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from bgcrane.bondgraph.graph import BondGraph
from bgcrane.bondgraph.loops import (
    ConstrainedEquations,
    PlanarBody,
    PlanarPin,
    PlanarSlider,
    planar_linkage,
)
from bgcrane.crane.cylinder_bodies import CylinderTree
from bgcrane.errors import InputError, ModelStructureError
from bgcrane.io.chain import Chain
from bgcrane.io.equipment import Equipment

__all__ = ["CraneLoops", "crane_with_cylinders"]

_PLANE_TOL = 1e-12  # [m], [-]: how far out of the x-z plane a point or axis may be


@dataclass(frozen=True)
class _Hinge:
    """A hinge of the tree: joint ``joint`` (index in the MJCF's qpos) turns body ``child``
    relative to ``parent`` (None: the ground) by sign·q̇ (rad/s, counter-clockwise in x-z)."""

    joint: int
    child: str
    parent: str | None
    sign: float


@dataclass(frozen=True)
class CraneLoops:
    """The crane's plain graph with its map to the MJCF's joints (crane_cylinders.xml).

    Attributes:
        graph: the bond graph (:func:`crane_with_cylinders`).
        bodies: its planar bodies (boom, jib, then barrel and rod of each cylinder).
        joint_names: the MJCF tree's joints in qpos order (:attr:`CylinderTree.names`).
        locked: the joints held at rest (the slew), whose position and rate must be 0.
        angle0_rad: each body's angle at qpos = 0 [rad], shape (nbodies,).
        angle_map: ∂φ/∂q, shape (nbodies, njoints): φ = angle0 + angle_map q.
        strokes: cylinder name -> the qpos index of its slide (the graph's 's_<name>').
        hinges: the tree's hinges (their accelerations from the graph's:
            :meth:`joint_accelerations`).
    """

    graph: BondGraph
    bodies: tuple[PlanarBody, ...]
    joint_names: tuple[str, ...]
    locked: tuple[str, ...]
    angle0_rad: np.ndarray
    angle_map: np.ndarray
    strokes: Mapping[str, int]
    hinges: tuple[_Hinge, ...]

    def _check_locked(self, q: np.ndarray, v: np.ndarray) -> None:
        for name in self.locked:
            k = self.joint_names.index(name)
            if q[k] != 0.0 or v[k] != 0.0:
                raise InputError(
                    f"qpos/qvel of {name}", "0 (the slew locked: module doc)", (q[k], v[k])
                )

    def state(self, eq: ConstrainedEquations, qpos: Any, qvel: Any) -> np.ndarray:
        """The graph's state at the MJCF's state (qpos, qvel), shape (njoints,) each, the
        loops closed (CylinderTree.qpos, a velocity in the null space of the closure's
        Jacobian): per body J ω [kg m²/s] and φ [rad], per cylinder the stroke s [m], the
        constraint gaps 0.

        Raises:
            InputError: a shape, or a locked joint not at rest.
        """
        q = np.asarray(qpos, dtype=float)
        v = np.asarray(qvel, dtype=float)
        n = len(self.joint_names)
        if q.shape != (n,) or v.shape != (n,):
            raise InputError("qpos, qvel", f"shape ({n},) each", (q.shape, v.shape))
        self._check_locked(q, v)
        phi = self.angle0_rad + self.angle_map @ q
        omega = self.angle_map @ v
        parts: dict[str, Any] = {}
        for b, p, w in zip(self.bodies, phi, omega, strict=True):
            parts[f"I_J_{b.name}"] = [b.inertia_kg_m2 * w]
            parts[f"phi_{b.name}"] = [p]
        for cyl, k in self.strokes.items():
            parts[f"s_{cyl}"] = [q[k]]
            parts[f"lambda_{cyl}_n"] = [0.0]
            parts[f"lambda_{cyl}_w"] = [0.0]
        return eq.pack(parts)

    def angular_accelerations(self, eq: ConstrainedEquations, xdot: Any) -> dict[str, float]:
        """Each body's ω̇ [rad/s²] from the graph's ẋ: its momentum rate over J."""
        xd = np.asarray(xdot)
        return {b.name: xd[eq.layout[f"I_J_{b.name}"]][0] / b.inertia_kg_m2 for b in self.bodies}

    def joint_accelerations(self, eq: ConstrainedEquations, xdot: Any) -> np.ndarray:
        """The MJCF's hinge accelerations q̈ [rad/s²] from the graph's ẋ, shape (njoints,):
        each hinge's sign·(ω̇_child − ω̇_parent); the locked joints 0; the strokes NaN (the
        graph integrates the stroke rate ṡ, its acceleration is no state's rate)."""
        acc = self.angular_accelerations(eq, xdot)
        out = np.full(len(self.joint_names), np.nan)
        for name in self.locked:
            out[self.joint_names.index(name)] = 0.0
        for h in self.hinges:
            parent = 0.0 if h.parent is None else acc[h.parent]
            out[h.joint] = h.sign * (acc[h.child] - parent)
        return out

    def pin_force(
        self,
        eq: ConstrainedEquations,
        x: Any,
        u: Mapping[str, Any] | None = None,
        pin: str = "boom_cylinder_rod",
    ) -> np.ndarray:
        """The force [N] (x, z), shape (2,), of pin ``pin`` on its second body: for a rod pin
        '<cylinder>_rod' the force of the crane body on the rod at the rod mount (the MJCF
        connect's λ, body2 the rod), the effort of the pin's 0-junction."""
        junction = self.graph.elements.get(pin)
        if junction is None:
            raise InputError("pin", "a pin of the graph", pin)
        vals = eq.evaluate(x, u)
        return np.real(vals[(self.graph.bonds_of(junction)[0].index, "e")]).copy()


def _planar_rotation(rot: np.ndarray, what: str) -> float:
    """The angle [rad] of a rotation about y (counter-clockwise in x-z: x to (cos, 0, sin))."""
    y = np.array([0.0, 1.0, 0.0])
    if np.max(np.abs(rot[1] - y)) > _PLANE_TOL or np.max(np.abs(rot[:, 1] - y)) > _PLANE_TOL:
        raise ModelStructureError("crane_with_cylinders", f"{what} is not a rotation about y")
    return math.atan2(float(rot[2, 0]), float(rot[0, 0]))


def _xz(p: np.ndarray, what: str) -> tuple[float, float]:
    if abs(float(p[1])) > _PLANE_TOL:
        raise ModelStructureError("crane_with_cylinders", f"{what} is out of the x-z plane")
    return float(p[0]), float(p[2])


def _hinge_sign(axis: np.ndarray, what: str) -> float:
    """+1 for an axis along −y (counter-clockwise in x-z), −1 along +y."""
    a = np.asarray(axis, dtype=float)
    if abs(abs(float(a[1])) - 1.0) > _PLANE_TOL:
        raise ModelStructureError("crane_with_cylinders", f"{what}'s axis is not along y")
    return -math.copysign(1.0, float(a[1]))


def crane_with_cylinders(
    *,
    chain: Chain | None = None,
    equipment: Equipment | None = None,
    gravity_m_s2: float = 9.81,
    closure: str = "multiplier",
) -> CraneLoops:
    """The planar luffing crane (slew locked: module doc) with both cylinders as barrel and
    rod bodies, as a plain bond graph with multiplier closures.

    Bodies (:class:`~bgcrane.bondgraph.loops.PlanarBody`, angle 0 along the world x):
    'boom', 'jib' (crane.urdf's links: mass, centre of mass, J the inertia about the joint
    axis), '<cylinder>_barrel' and '<cylinder>_rod' (the equipment's masses, centres of mass
    on the cylinder axis, J the transverse inertia). Pins: 'luff' (boom to the ground),
    'knuckle' (boom-jib), '<cylinder>_base' (the barrel's hinge at the base mount: to the
    ground when the mount is on the column, else the mount's body first), '<cylinder>_rod'
    (the rod mount's body first, the rod second: its effort is the force on the rod); sliders
    '<cylinder>' (:class:`~bgcrane.bondgraph.loops.PlanarSlider`, barrel-rod, closing the loop,
    force input '<cylinder>_force' [N], positive extending, as the MJCF's motor of that name).

    Args:
        chain: the crane; None reads ``models/urdf/crane.urdf``.
        equipment: the cylinders; None reads ``models/crane_equipment.toml``.
        gravity_m_s2: g [m/s²] along −z (the graph's −y).
        closure: 'multiplier' or 'rigid' (as :func:`~bgcrane.bondgraph.loops.planar_linkage`).

    Returns:
        :class:`CraneLoops`: the graph and its map to crane_cylinders.xml's joints.

    Raises:
        ModelStructureError: a crane joint other than the slew not about the horizontal y
            axis, or a mount out of the x-z plane (the graph is planar).
        InputError: a cylinder without barrel and rod masses.
    """
    tree = CylinderTree(chain, equipment)
    ch, eqp = tree.chain, tree.equipment
    names = tuple(tree.names)
    slew = eqp.slew_motor.joint
    locked = (slew,)
    ground = {-1, ch.joint_names.index(slew)}  # bodies that do not move with the slew at rest

    # World placements of the chain's bodies at qpos = 0 (the base frame is the world).
    place: list[np.ndarray] = []
    for i, joint in enumerate(ch.joints):
        parent = np.eye(4) if ch.parents[i] < 0 else place[ch.parents[i]]
        place.append(parent @ joint.origin)

    def frame_angle(body: int) -> float:
        return 0.0 if body < 0 else _planar_rotation(place[body][:3, :3], ch.bodies[body].name)

    # Which chain body each crane point belongs to, in the body frame [m].
    crane_points: dict[int, dict[str, np.ndarray]] = {}
    for i, joint in enumerate(ch.joints):
        if i in ground:
            continue
        crane_points.setdefault(i, {})["origin"] = np.zeros(3)
        if ch.parents[i] >= 0 and ch.parents[i] not in ground:
            crane_points.setdefault(ch.parents[i], {})[joint.name] = joint.origin[:3, 3]
    for c in tree.bodies:
        if c.base_body not in ground:
            crane_points.setdefault(c.base_body, {})[f"{c.cylinder.name}_base"] = c.base_m
        crane_points.setdefault(c.rod_body, {})[f"{c.cylinder.name}_rod"] = c.rod_m

    bodies: list[PlanarBody] = []
    angle0: list[float] = []
    rows: list[np.ndarray] = []
    hinges: list[_Hinge] = []
    row_of: dict[int, np.ndarray] = {}
    pins: list[PlanarPin | PlanarSlider] = []
    for i, joint in enumerate(ch.joints):
        if i in ground:
            continue
        body = ch.bodies[i]
        com = _xz(body.com_m, f"{body.name}'s centre of mass")
        points = {
            k: tuple(np.subtract(_xz(p, f"{body.name}'s point {k}"), com))
            for k, p in crane_points.get(i, {}).items()
        }
        if not joint.is_revolute:
            raise ModelStructureError("crane_with_cylinders", f"joint {joint.name} is no hinge")
        sign = _hinge_sign(joint.axis, joint.name)
        k = names.index(joint.name)
        parent = ch.parents[i]
        row = np.zeros(len(names)) if parent in ground else row_of[parent].copy()
        row[k] = sign
        row_of[i] = row
        bodies.append(PlanarBody(body.name, body.mass_kg, float(body.inertia_com[1, 1]), points))
        angle0.append(frame_angle(i))
        rows.append(row)
        parent_name = None if parent in ground else ch.bodies[parent].name
        hinges.append(_Hinge(k, body.name, parent_name, sign))
        if parent_name is None:
            pins.append(PlanarPin(joint.name, body.name, "origin"))
        else:
            pins.append(PlanarPin(joint.name, parent_name, joint.name, body.name, "origin"))

    strokes: dict[str, int] = {}
    for c in tree.bodies:
        cyl = c.cylinder
        n = cyl.name
        base_angle = frame_angle(c.base_body) if c.base_body >= 0 else 0.0
        tilt0 = _planar_rotation(c.rotation, f"{n}'s barrel frame")
        cb, cr = cyl.barrel_com_from_base_m, cyl.rod_com_from_rod_end_m
        barrel = PlanarBody(
            f"{n}_barrel",
            cyl.barrel_mass_kg,
            float(cyl.barrel_inertia_kg_m2[1]),
            {"hinge": (-cb, 0.0), "slide0": (c.length0_m - cb, 0.0)},
        )
        rod = PlanarBody(f"{n}_rod", cyl.rod_mass_kg, float(cyl.rod_inertia_kg_m2[1]),
                         {"pin": (cr, 0.0)})  # fmt: skip
        k_tilt = names.index(f"{n}_tilt")
        row = np.zeros(len(names)) if c.base_body in ground else row_of[c.base_body].copy()
        row[k_tilt] = 1.0  # the barrel's hinge axis is (0, −1, 0) in its frame
        for b in (barrel, rod):
            bodies.append(b)
            angle0.append(base_angle + tilt0)
            rows.append(row)
        base_name = None if c.base_body in ground else ch.bodies[c.base_body].name
        hinges.append(_Hinge(k_tilt, barrel.name, base_name, 1.0))
        strokes[n] = names.index(f"{n}_stroke")
        if base_name is None:
            pins.append(PlanarPin(f"{n}_base", barrel.name, "hinge"))
        else:
            pins.append(PlanarPin(f"{n}_base", base_name, f"{n}_base", barrel.name, "hinge"))
        pins.append(PlanarPin(f"{n}_rod", ch.bodies[c.rod_body].name, f"{n}_rod", rod.name, "pin"))
        pins.append(
            PlanarSlider(n, barrel.name, "slide0", rod.name, "pin", force_input=f"{n}_force")
        )

    graph = planar_linkage(
        "crane_cylinders_plain",
        bodies,
        pins,
        gravity_m_s2=gravity_m_s2,
        closure=closure,
        description="luffing crane (slew locked) with its cylinders as barrel and rod bodies, "
        "plain graph (seed Fig. 10 style), each barrel-rod slider closing its loop",
    )
    return CraneLoops(
        graph,
        tuple(bodies),
        names,
        locked,
        np.array(angle0),
        np.array(rows),
        strokes,
        tuple(hinges),
    )
