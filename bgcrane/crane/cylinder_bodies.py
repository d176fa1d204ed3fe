"""The crane with its hydraulic cylinders as bodies: models/mjcf/crane_cylinders.xml, generated.

Each cylinder of ``models/crane_equipment.toml`` that has mass becomes two bodies closing a
kinematic loop: a barrel hinged at the base mount (about the driven joint's axis) and a rod on
a slide joint in the barrel along the cylinder axis, its end pinned to the rod mount by a
``<connect>`` equality. The crane's bodies, joints and frames are those of
``models/urdf/crane.urdf`` (read by :func:`bgcrane.io.urdf.load_chain`); the drawing (geoms),
``<option>`` and the home pose of the crane come from ``models/mjcf/crane.xml``;
the cylinders' mounts, masses and force limits from the equipment file. One source: the
shipped file is what :func:`mjcf_text` writes (a test holds it to that), and
``python -m bgcrane.crane.cylinder_bodies [OUT] [--mass-scale S]`` writes it again.

The file is assembled at qpos = 0: every crane joint at 0 as in crane.urdf, each barrel's
frame along the cylinder there (its tilt and stroke 0 close the loop), so MuJoCo's and
Pinocchio's reading of the connects (satisfied at qpos0) hold. The keyframe ``home`` puts the
crane at crane.xml's home (luff 0.6, knuckle −0.6 rad) with the tilts and strokes that close
the loops there (:func:`closure`). Joint order (depth-first, MuJoCo's qpos): a body's crane
child before the barrels mounted on it, so the crane's joints come first.
"""

from __future__ import annotations

import argparse
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bgcrane.crane.cylinders import planar_triangle
from bgcrane.errors import InputError
from bgcrane.io.chain import Chain
from bgcrane.io.equipment import Cylinder, Equipment, load_equipment
from bgcrane.io.urdf import load_chain
from bgcrane.io.xmlfile import parse_xml_safely
from bgcrane.numerics.spatial import axis_rotation
from bgcrane.paths import data_path

__all__ = [
    "CylinderBodies",
    "CylinderTree",
    "closure",
    "crane_cylinders_path",
    "cylinder_bodies",
    "joint_names",
    "mjcf_text",
    "tree_qpos",
    "write_mjcf",
]


def crane_cylinders_path() -> Path:
    """The shipped file, ``models/mjcf/crane_cylinders.xml``."""
    return data_path("mjcf", "crane_cylinders.xml")


@dataclass(frozen=True)
class CylinderBodies:
    """Where a cylinder's barrel and rod sit, in the frame of the barrel's parent body.

    Attributes:
        cylinder: the equipment's cylinder.
        joint_index: the crane joint it drives (index in the chain).
        base_body: the chain body of the base mount (the joint's parent; −1: the fixed base).
        rod_body: the chain body of the rod mount (the joint's child).
        base_m: the base mount (the barrel's hinge) in the base body's frame [m], shape (3,).
        rod_m: the rod mount in the rod body's frame [m], shape (3,).
        axis: the barrel's hinge axis (the driven joint's axis) in the base body's frame,
            shape (3,).
        rotation: the barrel frame in the base body's frame at qpos = 0: x from the base mount
            to the rod mount, y = −axis (so the hinge is written ``axis="0 -1 0"`` as the
            crane's), shape (3, 3).
        length0_m: the pin-to-pin length at qpos = 0 [m] (the rod body's offset along x).
    """

    cylinder: Cylinder
    joint_index: int
    base_body: int
    rod_body: int
    base_m: np.ndarray
    rod_m: np.ndarray
    axis: np.ndarray
    rotation: np.ndarray
    length0_m: float

    def rod_mount_in_base(self, chain: Chain, theta_rad: float) -> np.ndarray:
        """The rod mount in the base body's frame at joint angle θ [rad], shape (3,)."""
        joint = chain.joints[self.joint_index]
        local = axis_rotation(joint.axis, np.asarray(theta_rad, dtype=float)) @ self.rod_m
        return joint.origin[:3, :3] @ local + joint.origin[:3, 3]


def _frame_point(chain: Chain, link: str, point_m: np.ndarray) -> tuple[int, np.ndarray]:
    frame = chain.frames[link]
    return frame.body, frame.placement[:3, :3] @ point_m + frame.placement[:3, 3]


def cylinder_bodies(chain: Chain, cylinder: Cylinder) -> CylinderBodies:
    """The barrel's and the rod's placement of a cylinder spanning one revolute joint.

    Raises:
        InputError, ModelStructureError: as :func:`bgcrane.crane.cylinders.planar_triangle` (the
            mounts must lie on the two sides of the joint, in its plane, for one hinge and one
            slide to close the loop).
    """
    tri = planar_triangle(chain, cylinder)  # checks sides and planarity
    j = tri.joint_index
    base_body, base = _frame_point(chain, cylinder.base_link, cylinder.base_point_m)
    rod_body, rod = _frame_point(chain, cylinder.rod_link, cylinder.rod_point_m)
    joint = chain.joints[j]
    axis = joint.origin[:3, :3] @ joint.axis
    axis = axis / np.linalg.norm(axis)
    partial = CylinderBodies(cylinder, j, base_body, rod_body, base, rod, axis, np.eye(3), 0.0)
    d = partial.rod_mount_in_base(chain, 0.0) - base
    length = float(np.linalg.norm(d))
    x = d / length
    y = -axis
    rotation = np.column_stack([x, y, np.cross(x, y)])
    return CylinderBodies(cylinder, j, base_body, rod_body, base, rod, axis, rotation, length)


def closure(chain: Chain, bodies: CylinderBodies, theta_rad: float) -> tuple[float, float]:
    """The barrel tilt [rad] and the rod stroke [m] that close a cylinder's loop at joint angle
    θ [rad]: the signed angle about the hinge axis from the qpos-0 direction to the base-to-rod
    vector, and the pin-to-pin length less its qpos-0 value."""
    d = bodies.rod_mount_in_base(chain, theta_rad) - bodies.base_m
    x0 = bodies.rotation[:, 0]
    # The hinge axis in the barrel frame is (0, −1, 0), i.e. +axis in the base frame.
    tilt = math.atan2(float(bodies.axis @ np.cross(x0, d)), float(x0 @ d))
    return tilt, float(np.linalg.norm(d)) - bodies.length0_m


def _num(x: float) -> str:
    """Shortest round-trip double, ``-0`` and ``.0`` dropped."""
    x = float(x) + 0.0
    text = repr(x)
    return text[:-2] if text.endswith(".0") else text


def _nums(xs) -> str:
    return " ".join(_num(x) for x in np.ravel(xs))


def _quat(rot: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix, w >= 0 (Shepperd's method: divide by
    the largest of 4w², 4x², 4y², 4z², so a zero component comes out exactly 0)."""
    tr = rot[0, 0] + rot[1, 1] + rot[2, 2]
    k = int(np.argmax([tr, rot[0, 0], rot[1, 1], rot[2, 2]]))
    if k == 0:
        w = math.sqrt(1.0 + tr) / 2.0
        q = [w, (rot[2, 1] - rot[1, 2]) / (4 * w), (rot[0, 2] - rot[2, 0]) / (4 * w),
             (rot[1, 0] - rot[0, 1]) / (4 * w)]  # fmt: skip
    else:
        i, j, m = (k - 1, k % 3, (k + 1) % 3)
        big = math.sqrt(1.0 + 2 * rot[i, i] - tr) / 2.0
        q = [0.0] * 4
        q[1 + i] = big
        q[0] = (rot[m, j] - rot[j, m]) / (4 * big)
        q[1 + j] = (rot[j, i] + rot[i, j]) / (4 * big)
        q[1 + m] = (rot[m, i] + rot[i, m]) / (4 * big)
    q = np.array(q)
    q = q if q[0] >= 0 else -q
    return q / np.linalg.norm(q)


def _pose_attrs(pos: np.ndarray, rot: np.ndarray) -> str:
    out = f'pos="{_nums(pos)}"'
    if not np.array_equal(rot, np.eye(3)):
        out += f' quat="{_nums(_quat(rot))}"'
    return out


def _inertial(mass: float, com: np.ndarray, inertia: np.ndarray) -> str:
    off = inertia[[0, 0, 1], [1, 2, 2]]
    if np.any(off != 0.0):
        tensor = f'fullinertia="{_nums(np.r_[np.diag(inertia), off])}"'
    else:
        tensor = f'diaginertia="{_nums(np.diag(inertia))}"'
    return f'<inertial pos="{_nums(com)}" mass="{_num(mass)}" {tensor}/>'


class _Template:
    """What the generated file takes from models/mjcf/crane.xml: drawing, options, home."""

    def __init__(self, path: Path):
        from lxml import etree

        root, _ = parse_xml_safely(path, kind="MJCF")
        self.path = path
        world = root.find("worldbody")
        self.root_body = world.find("body")
        self.geoms = {
            b.get("name"): [etree.tostring(g).decode().strip() for g in b.findall("geom")]
            for b in world.iter("body")
        }
        self.option = etree.tostring(root.find("option")).decode().strip()
        home = root.find("keyframe/key[@name='home']")
        self.home_qpos = [float(x) for x in home.get("qpos").split()]


def _crane_template() -> _Template:
    return _Template(data_path("mjcf", "crane.xml"))


def _indent(lines: list[str], depth: int) -> list[str]:
    return ["  " * depth + ln for ln in lines]


def _cylinder_xml(c: CylinderBodies, mass_scale: float) -> list[str]:
    cyl = c.cylinder
    name = cyl.name
    s = mass_scale
    bi, ri = cyl.barrel_inertia_kg_m2, cyl.rod_inertia_kg_m2
    rb = math.sqrt(bi[0] / cyl.barrel_mass_kg)  # drawn radii: the radii of gyration
    rr = math.sqrt(ri[0] / cyl.rod_mass_kg)
    barrel_in = _inertial(
        s * cyl.barrel_mass_kg, [cyl.barrel_com_from_base_m, 0, 0], s * np.diag(bi[[0, 1, 1]])
    )
    rod_in = _inertial(
        s * cyl.rod_mass_kg, [-cyl.rod_com_from_rod_end_m, 0, 0], s * np.diag(ri[[0, 1, 1]])
    )
    lb, lr = 2 * cyl.barrel_com_from_base_m, -2 * cyl.rod_com_from_rod_end_m
    return [
        f"<!-- {name}: barrel hinged at the base mount, rod sliding along the axis (x). -->",
        f'<body name="{name}_barrel" {_pose_attrs(c.base_m, c.rotation)}>',
        f"  {barrel_in}",
        f'  <joint name="{name}_tilt" type="hinge" axis="0 -1 0"/>',
        f'  <geom name="{name}_barrel" type="cylinder" fromto="0 0 0 {_num(lb)} 0 0" '
        f'size="{_num(rb)}"/>',
        f'  <site name="{name}_barrel_pin" pos="0 0 0"/>',
        f'  <body name="{name}_piston_rod" pos="{_num(c.length0_m)} 0 0">',
        f"    {rod_in}",
        f'    <joint name="{name}_stroke" type="slide" axis="1 0 0"/>',
        f'    <geom name="{name}_piston_rod" type="cylinder" fromto="0 0 0 {_num(lr)} 0 0" '
        f'size="{_num(rr)}"/>',
        f'    <site name="{name}_rod_pin" pos="0 0 0"/>',
        "  </body>",
        "</body>",
    ]


def _with_mass(equipment: Equipment) -> list[Cylinder]:
    cyls = list(equipment.cylinders.values())
    for cyl in cyls:
        if not cyl.has_mass:
            raise InputError(
                f"cylinders.{cyl.name}", "a cylinder with barrel and rod masses", "no mass keys"
            )
    return cyls


def mjcf_text(
    *,
    mass_scale: float = 1.0,
    chain: Chain | None = None,
    equipment: Equipment | None = None,
) -> str:
    """The MJCF of the crane with its cylinders as bodies.

    Args:
        mass_scale: factor s >= 0 on every barrel's and rod's mass and inertia (1: the
            equipment's steel; 0: massless cylinders, which MuJoCo refuses to compile but
            bgcrane's loop model reads).
        chain: the crane; None reads ``models/urdf/crane.urdf``.
        equipment: the equipment; None reads ``models/crane_equipment.toml``.

    Returns:
        The file's text.

    Raises:
        InputError: a negative or non-finite mass_scale, or a cylinder without masses.
    """
    if not (math.isfinite(mass_scale) and mass_scale >= 0.0):
        raise InputError("mass_scale", "a finite number >= 0", mass_scale)
    chain = load_chain(data_path("urdf", "crane.urdf")) if chain is None else chain
    equipment = load_equipment() if equipment is None else equipment
    tpl = _crane_template()
    cyls = [cylinder_bodies(chain, c) for c in _with_mass(equipment)]
    root_name = tpl.root_body.get("name")
    root_frame = chain.frames[root_name].placement  # the URDF root link's frame is the world
    to_root = np.linalg.inv(root_frame)

    # Sites: the cylinder mounts (crane.xml's names) and every URDF link frame fixed to a body
    # that is not the body's own link (jib_tip).
    sites: dict[int, list[str]] = {}
    for c in cyls:
        for body, point, suffix in ((c.base_body, c.base_m, "base"), (c.rod_body, c.rod_m, "rod")):
            sites.setdefault(body, []).append(
                f'<site name="{c.cylinder.name}_{suffix}" pos="{_nums(point)}"/>'
            )
    own = {b.name for b in chain.bodies} | {chain.base_link, root_name}
    for frame in chain.frames.values():
        if frame.name not in own and frame.body >= 0:
            sites.setdefault(frame.body, []).append(
                f'<site name="{frame.name}" {_pose_attrs(frame.placement[:3, 3], frame.placement[:3, :3])}/>'  # noqa: E501
            )

    def body_xml(i: int) -> list[str]:
        joint, body = chain.joints[i], chain.bodies[i]
        origin = joint.origin if chain.parents[i] >= 0 else to_root @ joint.origin
        jtype = "hinge" if joint.is_revolute else "slide"
        jline = f'<joint name="{joint.name}" type="{jtype}" axis="{_nums(joint.axis)}"'
        if joint.lower is not None and joint.upper is not None:
            jline += f' range="{_nums([joint.lower, joint.upper])}"'
        lines = [
            _inertial(body.mass_kg, body.com_m, body.inertia_com),
            jline + "/>",
            *tpl.geoms.get(body.name, []),
            *sites.get(i, []),
        ]
        for k in range(len(chain.joints)):
            if chain.parents[k] == i:
                lines += body_xml(k)
        for c in cyls:
            if c.base_body == i:
                lines += _cylinder_xml(c, mass_scale)
        return [
            f'<body name="{body.name}" {_pose_attrs(origin[:3, 3], origin[:3, :3])}>',
            *_indent(lines, 1),
            "</body>",
        ]

    base = chain.base_body
    root_lines = [
        "<!-- Welded to the deck: no joint, its mass does not enter the dynamics. -->",
        f'<body name="{root_name}" {_pose_attrs(root_frame[:3, 3], root_frame[:3, :3])}>',
        "  "
        + _inertial(
            base.mass_kg,
            to_root[:3, :3] @ base.com_m + to_root[:3, 3],
            to_root[:3, :3] @ base.inertia_com @ to_root[:3, :3].T,
        ),
        *_indent(tpl.geoms.get(root_name, []), 1),
    ]
    for k in range(len(chain.joints)):
        if chain.parents[k] < 0:
            root_lines += _indent(body_xml(k), 1)
    root_lines.append("</body>")

    tree = CylinderTree(chain, equipment)
    names = tree.names
    qpos = tree.qpos(tpl.home_qpos[: chain.dof])
    equality = [
        f'<connect name="{c.cylinder.name}_pin" body1="{chain.bodies[c.rod_body].name}" '
        f'body2="{c.cylinder.name}_piston_rod" anchor="{_nums(c.rod_m)}"/>'
        for c in cyls
    ]
    slew = equipment.slew_motor
    actuators = [
        f'<motor name="slew_motor" joint="{slew.joint}" gear="1" '
        f'ctrlrange="{_nums([-slew.max_torque_n_m, slew.max_torque_n_m])}"/>',
        "<!-- Cylinder force [N] between barrel and rod, positive pushing (extending). -->",
        *(
            f'<motor name="{c.cylinder.name}_force" joint="{c.cylinder.name}_stroke" gear="1" '
            f'ctrlrange="{_nums([-c.cylinder.max_force_n, c.cylinder.max_force_n])}"/>'
            for c in cyls
        ),
    ]
    zeros_v = " ".join("0" for _ in names)
    zeros_u = " ".join("0" for _ in actuators[:1] + cyls)
    scale_note = "" if mass_scale == 1.0 else f" Cylinder masses x {_num(mass_scale)}."
    lines = [
        '<mujoco model="crane_cylinders">',
        "  <!-- Generated by bgcrane.crane.cylinder_bodies from models/urdf/crane.urdf (bodies,",
        "       joints, frames), models/crane_equipment.toml (mounts, cylinder masses, limits)",
        "       and models/mjcf/crane.xml (geoms, options, home): do not edit, regenerate with",
        "       python -m bgcrane.crane.cylinder_bodies.  Each cylinder is a barrel hinged at",
        "       its base mount and a rod on a slide joint, pinned to the rod mount by a",
        "       connect; the file is assembled at qpos = 0 (crane joints 0, loops closed)."
        + scale_note,
        f"       Joints (qpos order): {' '.join(names)}. -->",
        '  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>',
        *_indent([tpl.option], 1),
        "  <worldbody>",
        *_indent(root_lines, 2),
        "  </worldbody>",
        "  <equality>",
        *_indent(equality, 2),
        "  </equality>",
        "  <actuator>",
        *_indent(actuators, 2),
        "  </actuator>",
        "  <keyframe>",
        "    <!-- crane.xml's home (boom 0.6 rad up, jib horizontal), the loops closed there. -->",
        f'    <key name="home" qpos="{_nums(qpos)}" qvel="{zeros_v}" ctrl="{zeros_u}"/>',
        "  </keyframe>",
        "</mujoco>",
        "",
    ]
    return "\n".join(lines)


class CylinderTree:
    """The generated file's tree in terms of the crane: joint order and loop-closing qpos.

    Args:
        chain: the crane; None reads ``models/urdf/crane.urdf``.
        equipment: the equipment; None reads ``models/crane_equipment.toml``.

    Attributes:
        chain, equipment: as given (or read).
        bodies: each cylinder's :class:`CylinderBodies`, in the equipment's order.
        names: the tree's joints in qpos order (depth-first; a body's crane child first, then
            the barrels on it in the equipment's order, each barrel's tilt before its stroke).
        crane_index: the tree index of each crane joint, in the chain's order, shape (n,).
        stroke_index: the tree index of each cylinder's slide, equipment order, shape (ncyl,).
    """

    def __init__(self, chain: Chain | None = None, equipment: Equipment | None = None):
        self.chain = load_chain(data_path("urdf", "crane.urdf")) if chain is None else chain
        self.equipment = load_equipment() if equipment is None else equipment
        self.bodies = [cylinder_bodies(self.chain, c) for c in _with_mass(self.equipment)]
        ch = self.chain

        def walk(i: int) -> list[str]:
            out = [ch.joints[i].name]
            for k in range(len(ch.joints)):
                if ch.parents[k] == i:
                    out += walk(k)
            for c in self.bodies:
                if c.base_body == i:
                    out += [f"{c.cylinder.name}_tilt", f"{c.cylinder.name}_stroke"]
            return out

        self.names = [n for k in range(len(ch.joints)) if ch.parents[k] < 0 for n in walk(k)]
        self.crane_index = np.array([self.names.index(n) for n in ch.joint_names])
        self.stroke_index = np.array(
            [self.names.index(f"{c.cylinder.name}_stroke") for c in self.bodies]
        )
        self._tilt_index = [self.names.index(f"{c.cylinder.name}_tilt") for c in self.bodies]

    def qpos(self, q_crane) -> np.ndarray:
        """The tree's qpos at crane configuration q (loops closed by :func:`closure`).

        Args:
            q_crane: the crane's joints [rad], shape (n,) in crane.urdf's order.

        Returns:
            qpos [rad or m], shape (n + 2 ncyl,) in :attr:`names` order.
        """
        q = np.asarray(q_crane, dtype=float)
        if q.shape != (self.chain.dof,):
            raise InputError("q_crane", f"shape ({self.chain.dof},)", q.shape)
        out = np.zeros(len(self.names))
        out[self.crane_index] = q
        for c, ti, si in zip(self.bodies, self._tilt_index, self.stroke_index, strict=True):
            out[ti], out[si] = closure(self.chain, c, float(q[c.joint_index]))
        return out


def joint_names(chain: Chain | None = None, equipment: Equipment | None = None) -> list[str]:
    """The generated file's joints in qpos order (:attr:`CylinderTree.names`)."""
    return list(CylinderTree(chain, equipment).names)


def tree_qpos(q_crane, *, chain: Chain | None = None, equipment: Equipment | None = None):
    """The generated file's qpos at crane configuration q [rad], shape (n,): the loops closed
    (:meth:`CylinderTree.qpos`), shape (n + 2 ncyl,)."""
    return CylinderTree(chain, equipment).qpos(q_crane)


def write_mjcf(path: str | os.PathLike, *, mass_scale: float = 1.0) -> Path:
    """Write :func:`mjcf_text` of the shipped crane and equipment to ``path``; returns it."""
    path = Path(path)
    path.write_text(mjcf_text(mass_scale=mass_scale), encoding="utf-8")
    return path


def main(argv: list[str] | None = None) -> int:
    """``python -m bgcrane.crane.cylinder_bodies [OUT] [--mass-scale S]``: write the file (default:
    the shipped models/mjcf/crane_cylinders.xml)."""
    parser = argparse.ArgumentParser(prog="python -m bgcrane.crane.cylinder_bodies")
    parser.add_argument("out", nargs="?", default=None, help="file to write")
    parser.add_argument("--mass-scale", type=float, default=1.0, help="cylinder mass factor")
    args = parser.parse_args(argv)
    out = crane_cylinders_path() if args.out is None else Path(args.out)
    write_mjcf(out, mass_scale=args.mass_scale)
    return 0


if __name__ == "__main__":  # pragma: no cover - the command line
    raise SystemExit(main())
