"""What an MJCF with loop closures says, read from the file, and the shape of an engine's reading.

Both loop adapters (:mod:`.pinocchio_loops`, :mod:`.mujoco_loops`) read the file here first
(with lxml through :func:`bgcrane.io.xmlfile.parse_xml_safely`, never through an engine) and refuse
what neither engine can be trusted to load the same way: a joint other than ``hinge`` or
``slide`` (MuJoCo's default type is ``hinge``), an unnamed joint (joints are matched by name), a
body with more than one joint, a joint on the root body, more than one root body under
``<worldbody>`` (Pinocchio 4.1's parser reads only the first and drops the others silently),
an equality other than ``connect`` or ``weld``, and an inactive one. Each engine then reports
what it loaded as a :class:`LoopsReading` of the same shape, all of it in world coordinates at
qpos = 0, so that a stage can compare the two readings before any dynamics: the joints (file
order = MuJoCo's qpos order) with the mass each one moves, and the constraints with their
anchor points.

No engine is imported here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bgcrane.errors import ModelFileError
from bgcrane.io.xmlfile import parse_xml_safely

__all__ = [
    "ConstraintReading",
    "FileEquality",
    "FileJoint",
    "FileSite",
    "JointReading",
    "LoopFile",
    "LoopsReading",
    "quat_to_matrix",
    "read_loop_file",
]

#: Joint types the adapters accept (the spec's subset).
JOINT_TYPES = ("hinge", "slide")
#: Equality types the adapters accept: ``connect`` is 3 rows (a point), ``weld`` 6 (a frame).
EQUALITY_ROWS = {"connect": 3, "weld": 6}
#: MuJoCo's default ``<option gravity>`` [m/s²], taken when the file writes none.
DEFAULT_GRAVITY_M_S2 = (0.0, 0.0, -9.81)


@dataclass(frozen=True)
class JointReading:
    """One joint as an engine loaded it, at qpos = 0, world axes.

    Attributes:
        name: the joint's name in the file.
        kind: ``'hinge'`` or ``'slide'``.
        engine_type: the engine's own name of the joint type (e.g. ``'JointModelRY'``).
        axis_world: unit axis (3,).
        anchor_world_m: a point of the axis (3,) [m] (for a slide, the joint frame's origin).
        mass_kg: mass the joint carries in its own body (its body and the joint-less bodies
            welded to it).
        com_world_m: that mass's centre (3,) [m].
        inertia_world_kg_m2: its inertia about ``com_world_m`` (3, 3) [kg m²].
    """

    name: str
    kind: str
    engine_type: str
    axis_world: np.ndarray
    anchor_world_m: np.ndarray
    mass_kg: float
    com_world_m: np.ndarray
    inertia_world_kg_m2: np.ndarray


@dataclass(frozen=True)
class ConstraintReading:
    """One loop-closure constraint as an engine loaded it, at qpos = 0, world coordinates.

    Attributes:
        index: its place among the file's ``<equality>`` children.
        kind: ``'connect'`` (3 rows) or ``'weld'`` (6 rows).
        name: the equality's name in the file, or ``''``.
        joint1, joint2: the joint whose body carries each side, ``None`` for the world (the
            root body and everything welded to it).
        anchor1_world_m, anchor2_world_m: the point of each side (3,) [m]; equal when the file is
            assembled at qpos = 0.
        frame1_world, frame2_world: each side's frame (4, 4) homogeneous, for a weld the
            orientations that must be kept (for a connect only the origins count).
        solref, solimp: MuJoCo's softness in force ((2,), (5,)), ``None`` for a rigid engine.
    """

    index: int
    kind: str
    name: str
    joint1: str | None
    joint2: str | None
    anchor1_world_m: np.ndarray
    anchor2_world_m: np.ndarray
    frame1_world: np.ndarray
    frame2_world: np.ndarray
    solref: np.ndarray | None = None
    solimp: np.ndarray | None = None


@dataclass(frozen=True)
class LoopsReading:
    """What one engine loaded from a loop MJCF (same shape for every engine).

    Attributes:
        engine: ``'pinocchio'`` or ``'mujoco'``, with its version.
        gravity_m_s2: gravity in force (3,) [m/s²].
        joints: in the file's depth-first order (MuJoCo's qpos order).
        constraints: in the file's order of ``<equality>`` children.
        notes: what the adapter changed after the engine's parser, and why (e.g. a placement
            Pinocchio's parser left unset), one sentence each.
    """

    engine: str
    gravity_m_s2: np.ndarray
    joints: tuple[JointReading, ...]
    constraints: tuple[ConstraintReading, ...]
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class FileJoint:
    """A joint as the file writes it: ``name``, ``kind``, the ``body`` it moves."""

    name: str
    kind: str
    body: str


@dataclass(frozen=True)
class FileSite:
    """A site: its ``body`` and pose in that body (``pos`` (3,) [m], ``quat`` (4,) w x y z)."""

    name: str
    body: str
    pos: np.ndarray
    quat: np.ndarray


@dataclass(frozen=True)
class FileEquality:
    """An ``<equality>`` child: ``kind``, ``name``, the two bodies it joins (``body2`` ``None`` for
    the world) and the two sites when it is written with sites."""

    index: int
    kind: str
    name: str
    body1: str
    body2: str | None
    site1: str | None
    site2: str | None


@dataclass(frozen=True)
class LoopFile:
    """The facts of a loop MJCF the adapters rely on (read with lxml, checked).

    Attributes:
        path: the file.
        gravity_m_s2: ``<option gravity>`` or MuJoCo's default (3,) [m/s²].
        root: the root body's name (fixed to the world).
        joints: depth-first (MuJoCo's qpos order).
        parent: each body's parent body (the root's is ``None``).
        joint_of_body: each body's own joint, ``None`` for a body welded to its parent.
        body_pose: each body's pose in its parent (4, 4) (the root's: in the world).
        sites: by name.
        equalities: in file order.
    """

    path: Path
    gravity_m_s2: np.ndarray
    root: str
    joints: tuple[FileJoint, ...]
    parent: dict[str, str | None]
    joint_of_body: dict[str, str | None]
    body_pose: dict[str, np.ndarray]
    sites: dict[str, FileSite]
    equalities: tuple[FileEquality, ...]

    def moving_joint(self, body: str | None) -> str | None:
        """The joint that carries ``body``: its own, or its nearest ancestor's; ``None`` when it
        is welded to the world."""
        while body is not None:
            joint = self.joint_of_body[body]
            if joint is not None:
                return joint
            body = self.parent[body]
        return None

    def world_pose(self, body: str) -> np.ndarray:
        """Pose (4, 4) of ``body`` in the world at qpos = 0 (joints at zero)."""
        pose = np.eye(4)
        while body is not None:
            pose = self.body_pose[body] @ pose
            body = self.parent[body]
        return pose

    def site_world_pose(self, site: str) -> np.ndarray:
        """Pose (4, 4) of a site in the world at qpos = 0."""
        s = self.sites[site]
        local = np.eye(4)
        local[:3, :3] = quat_to_matrix(s.quat)
        local[:3, 3] = s.pos
        return self.world_pose(s.body) @ local

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)


def quat_to_matrix(quat) -> np.ndarray:
    """Rotation matrix (3, 3) of a quaternion (w, x, y, z), normalised as MuJoCo does."""
    w, x, y, z = np.asarray(quat, dtype=float) / np.linalg.norm(quat)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _numbers(path, el, attr, count, default):
    text = el.get(attr)
    if text is None:
        return np.array(default, dtype=float)
    try:
        values = [float(t) for t in text.split()]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise ModelFileError(
            path, f"{attr} must be {count} finite numbers", element=_where(el), value=text
        )
    return np.array(values)


def _where(el) -> str:
    name = el.get("name")
    return f"<{el.tag} name='{name}'>" if name else f"<{el.tag}> (line {el.sourceline})"


#: What a top-level ``<default>`` may set: drawing (geoms, sites), and joints' zero damping,
#: armature, friction and stiffness, which leave the dynamics as the engines read them alike.
_DEFAULT_JOINT_ZEROS = ("damping", "armature", "frictionloss", "stiffness")


def _check_default(path, el) -> None:
    """A ``<default>`` the adapters accept: one class (no nested ones), its joint defaults
    zeros of :data:`_DEFAULT_JOINT_ZEROS`, equalities' solref/solimp, geoms and sites."""
    for child in el:
        if not isinstance(child.tag, str):
            continue
        if child.tag in ("geom", "site"):
            continue
        if child.tag == "equality" and set(child.attrib) <= {"solref", "solimp"}:
            continue  # MuJoCo's softness; Pinocchio's constraints are rigid either way
        if child.tag == "joint" and all(
            k in _DEFAULT_JOINT_ZEROS and float(v) == 0.0 for k, v in child.attrib.items()
        ):
            continue
        raise ModelFileError(
            path,
            "the loop adapters read a <default> of geoms, sites, equalities' solref/solimp and "
            "zero joint damping, armature, friction or stiffness only (no classes, no joint "
            "type, axis or range)",
            element=_where(child),
        )


def read_loop_file(path) -> LoopFile:
    """Read and check a loop MJCF (the spec's subset).

    Raises:
        ModelFileError: naming the file, the element and the value, for what the adapters
            refuse (see the module's docstring) and for anything
            :func:`bgcrane.io.xmlfile.parse_xml_safely` refuses.
    """
    path = Path(path)
    root, _ = parse_xml_safely(path, kind="MJCF")
    gravity = np.array(DEFAULT_GRAVITY_M_S2)
    for option in root.iter("option"):
        gravity = _numbers(path, option, "gravity", 3, gravity)
    for el in root.iter("include", "frame", "replicate", "attach"):
        raise ModelFileError(
            path, "the loop adapters read no frames or composed bodies", element=_where(el)
        )
    for el in root.iter("default"):
        _check_default(path, el)
    worldbody = root.find("worldbody")
    bodies = [] if worldbody is None else worldbody.findall("body")
    if len(bodies) != 1:
        raise ModelFileError(
            path,
            "<worldbody> must hold exactly one root <body> (Pinocchio's parser reads only the "
            "first one and drops the others)",
            element="<worldbody>",
            value=len(bodies),
        )
    if worldbody is not None and worldbody.findall("site"):
        raise ModelFileError(
            path, "put world sites on the root body", element=_where(worldbody.find("site"))
        )
    top = bodies[0]
    for el in top.iter("body", "site", "inertial", "joint"):
        for attr in ("euler", "axisangle", "xyaxes", "zaxis"):
            if el.get(attr) is not None:
                raise ModelFileError(
                    path, "write orientations as quat (w x y z)", element=_where(el),
                    value=f"{attr}={el.get(attr)!r}",
                )  # fmt: skip
    joints: list[FileJoint] = []
    parent: dict[str, str | None] = {}
    joint_of_body: dict[str, str | None] = {}
    body_pose: dict[str, np.ndarray] = {}
    sites: dict[str, FileSite] = {}
    for body in top.iter("body"):
        name = body.get("name")
        if not name:
            raise ModelFileError(path, "every body needs a name", element=_where(body))
        if body.find("inertial") is None:
            # Pinocchio 4.1's MJCF parser stops ("Cannot get inertia from geom and no inertia
            # was found") on a body without one, even the root fixed to the world.
            raise ModelFileError(
                path,
                "every body needs an <inertial> for Pinocchio's MJCF parser, even one fixed to "
                "the world (its mass never moves)",
                element=_where(body),
            )
        up = body.getparent()
        parent[name] = up.get("name") if up.tag == "body" else None
        pose = np.eye(4)
        pose[:3, :3] = quat_to_matrix(_numbers(path, body, "quat", 4, (1, 0, 0, 0)))
        pose[:3, 3] = _numbers(path, body, "pos", 3, (0, 0, 0))
        body_pose[name] = pose
        own = body.findall("joint") + body.findall("freejoint")
        if body is top and own:
            raise ModelFileError(
                path, "the root body is fixed to the world: it takes no joint",
                element=_where(own[0]),
            )  # fmt: skip
        if len(own) > 1:
            raise ModelFileError(
                path, "a body takes at most one joint", element=_where(body), value=len(own)
            )
        joint_of_body[name] = None
        for joint in own:
            kind = "free" if joint.tag == "freejoint" else joint.get("type", "hinge")
            if kind not in JOINT_TYPES:
                raise ModelFileError(
                    path, "the loop adapters take hinge and slide joints only",
                    element=_where(joint), value=kind,
                )  # fmt: skip
            jname = joint.get("name")
            if not jname:
                raise ModelFileError(
                    path, "every joint needs a name (engines' joints are matched by name)",
                    element=_where(joint),
                )  # fmt: skip
            joints.append(FileJoint(jname, kind, name))
            joint_of_body[name] = jname
        for site in body.findall("site"):
            sname = site.get("name")
            if sname:
                sites[sname] = FileSite(
                    sname,
                    name,
                    _numbers(path, site, "pos", 3, (0, 0, 0)),
                    _numbers(path, site, "quat", 4, (1, 0, 0, 0)),
                )
    equalities: list[FileEquality] = []
    for block in root.findall("equality"):
        for el in block:
            if not isinstance(el.tag, str):
                continue
            if el.tag not in EQUALITY_ROWS:
                raise ModelFileError(
                    path, "the loop adapters take connect and weld equalities only",
                    element=_where(el), value=el.tag,
                )  # fmt: skip
            if el.get("active", "true") != "true":
                raise ModelFileError(
                    path, "an inactive equality is not a loop closure", element=_where(el),
                    value=el.get("active"),
                )  # fmt: skip
            s1, s2 = el.get("site1"), el.get("site2")
            if s1 is not None or s2 is not None:
                for s in (s1, s2):
                    if s not in sites:
                        raise ModelFileError(path, "site not found", element=_where(el), value=s)
                b1, b2 = sites[s1].body, sites[s2].body
            else:
                b1, b2 = el.get("body1"), el.get("body2")
                for b in (b1,) + ((b2,) if b2 is not None else ()):
                    if b not in parent:
                        raise ModelFileError(path, "body not found", element=_where(el), value=b)
            equalities.append(
                FileEquality(len(equalities), el.tag, el.get("name", ""), b1, b2, s1, s2)
            )
    return LoopFile(
        path, gravity, top.get("name"), tuple(joints), parent, joint_of_body, body_pose, sites,
        tuple(equalities),
    )  # fmt: skip
