"""Read a URDF serial chain (through yourdfpy) into a typed, validated kinematic description."""

from __future__ import annotations

import io
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import ModelFileError, ModelStructureError

__all__ = ["Body", "Chain", "Frame", "Joint", "load_chain", "parse_xml_safely"]

#: Largest model file read [bytes]; a URDF of a serial chain is a few kB.
MAX_FILE_BYTES = 8 * 1024 * 1024
#: Joint types that move and are supported.
MOVING_TYPES = ("revolute", "continuous", "prismatic")
#: Joint types that URDF defines but a fixed-base serial chain cannot hold.
UNSUPPORTED_TYPES = ("floating", "planar")


@dataclass(frozen=True)
class Joint:
    """A moving joint of the chain.

    Attributes:
        name: joint name in the URDF.
        type: ``'revolute'``, ``'continuous'`` or ``'prismatic'``.
        origin: pose of the joint frame in the frame of the moving parent body (the body of the
            previous moving joint, or the fixed base), shape (4, 4); the child body frame
            coincides with the joint frame at q = 0.
        axis: unit joint axis in the joint frame, shape (3,).
        lower, upper: position limits [rad or m], or None (continuous, or not given).
        effort: effort limit [N m or N], or None.
        velocity: velocity limit [rad/s or m/s], or None.
    """

    name: str
    type: str
    origin: np.ndarray
    axis: np.ndarray
    lower: float | None = None
    upper: float | None = None
    effort: float | None = None
    velocity: float | None = None

    @property
    def is_revolute(self) -> bool:
        """True for revolute and continuous joints."""
        return self.type != "prismatic"


@dataclass(frozen=True)
class Body:
    """The rigid body moved by one joint, with every fixed descendant link merged into it.

    Attributes:
        name: the URDF link that is the joint's child.
        mass_kg: total mass [kg] (zero for a massless frame).
        com_m: centre of mass in the body frame [m], shape (3,).
        inertia_com: rotational inertia about the COM in body axes [kg m^2], shape (3, 3).
        links: names of the URDF links merged into this body (its own first).
    """

    name: str
    mass_kg: float
    com_m: np.ndarray
    inertia_com: np.ndarray
    links: tuple[str, ...]


@dataclass(frozen=True)
class Frame:
    """A URDF link frame, fixed to a body.

    Attributes:
        name: link name.
        body: index of the body it is fixed to, or -1 for the fixed base.
        placement: pose of the frame in that body's frame (or in the world), shape (4, 4).
    """

    name: str
    body: int
    placement: np.ndarray


@dataclass(frozen=True)
class Chain:
    """A fixed-base serial chain read from a URDF.

    Attributes:
        name: the robot name.
        path: the URDF file.
        joints: the moving joints from the base to the tip, length n.
        bodies: ``bodies[i]`` is moved by ``joints[i]``, length n.
        frames: every URDF link by name (including the base and merged fixed links).
        base_link: the root link (its mass, if any, is welded to the world).
    """

    name: str
    path: str
    joints: tuple[Joint, ...]
    bodies: tuple[Body, ...]
    frames: dict[str, Frame] = field(default_factory=dict)
    base_link: str = ""

    @property
    def dof(self) -> int:
        """Number of degrees of freedom n."""
        return len(self.joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names from base to tip."""
        return tuple(j.name for j in self.joints)

    @property
    def leaf_frame(self) -> str:
        """The last URDF link fixed to the last body (the chain's tip frame)."""
        last = len(self.bodies) - 1
        names = [f.name for f in self.frames.values() if f.body == last]
        return names[-1]


def parse_xml_safely(path: str | os.PathLike, *, kind: str = "URDF"):
    """Read and parse an XML model file without trusting it.

    No DTD is loaded, no entity is expanded, nothing outside the file is read, and the size is
    bounded, so an entity bomb, an external entity (XXE) or a huge file gives an error, not a
    hang or a leak.

    Args:
        path: the file.
        kind: what the file should be, for messages (``'URDF'``, ``'MJCF'``).

    Returns:
        (root element, the bytes read).

    Raises:
        ModelFileError: missing, unreadable, too large, not XML, truncated, or with a DTD.
    """
    from lxml import etree

    path = Path(path)
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise ModelFileError(path, f"{kind} file not found") from None
    except OSError as exc:
        raise ModelFileError(path, f"cannot read {kind} file: {exc.strerror}") from None
    if not path.is_file():
        raise ModelFileError(path, f"{kind} path is not a regular file")
    if size > MAX_FILE_BYTES:
        raise ModelFileError(path, f"{kind} file is larger than {MAX_FILE_BYTES} bytes", value=size)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ModelFileError(path, f"cannot read {kind} file: {exc.strerror}") from None
    parser = etree.XMLParser(
        resolve_entities=False,
        no_network=True,
        load_dtd=False,
        dtd_validation=False,
        huge_tree=False,
        remove_comments=True,
    )
    try:
        root = etree.fromstring(data, parser=parser)
    except etree.XMLSyntaxError as exc:
        raise ModelFileError(
            path, f"not well-formed XML: {exc.msg}", element=f"line {exc.lineno}"
        ) from None
    except ValueError as exc:
        raise ModelFileError(path, f"not XML: {exc}") from None
    if root is None:
        raise ModelFileError(path, f"not XML: empty {kind} file")
    doc = root.getroottree().docinfo
    if doc.doctype or doc.internalDTD is not None:
        raise ModelFileError(
            path,
            "a DOCTYPE (DTD or entity declarations) is not allowed in a model file",
            element="<!DOCTYPE>",
        )
    return root, data


def _numbers(path, element: str, text: str | None, count: int, *, default: str) -> np.ndarray:
    raw = default if text is None else text
    try:
        values = [float(t) for t in raw.split()]
    except ValueError:
        raise ModelFileError(
            path, f"expected {count} numbers", element=element, value=raw
        ) from None
    if len(values) != count:
        raise ModelFileError(path, f"expected {count} numbers", element=element, value=raw)
    if not all(math.isfinite(v) for v in values):
        raise ModelFileError(
            path, "numbers must be finite (no NaN or Inf)", element=element, value=raw
        )
    return np.array(values)


def _check_raw_tree(path, root) -> None:
    """Checks that yourdfpy does not make (it fills missing values with defaults)."""
    if root.tag != "robot":
        raise ModelFileError(
            path, "the root element of a URDF must be <robot>", element=f"<{root.tag}>"
        )
    for link in root.iter("link"):
        lname = link.get("name")
        if not lname:
            raise ModelFileError(path, "a <link> has no name", element="link")
        for inertial in link.findall("inertial"):
            where = f"link '{lname}' / inertial"
            mass = inertial.find("mass")
            if mass is None or mass.get("value") is None:
                raise ModelFileError(path, "an <inertial> needs <mass value=...>", element=where)
            m = _numbers(path, f"{where} / mass", mass.get("value"), 1, default="0")[0]
            if m < 0:
                raise ModelFileError(
                    path, "mass must not be negative", element=f"{where} / mass", value=m
                )
            inertia = inertial.find("inertia")
            if inertia is None:
                raise ModelFileError(
                    path, "an <inertial> needs an <inertia> element", element=where
                )
            for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
                if inertia.get(key) is None:
                    raise ModelFileError(
                        path, f"<inertia> lacks the attribute {key}", element=f"{where} / inertia"
                    )
                _numbers(path, f"{where} / inertia / {key}", inertia.get(key), 1, default="0")
            origin = inertial.find("origin")
            if origin is not None:
                _numbers(path, f"{where} / origin / xyz", origin.get("xyz"), 3, default="0 0 0")
                _numbers(path, f"{where} / origin / rpy", origin.get("rpy"), 3, default="0 0 0")
    for joint in root.iter("joint"):
        jname = joint.get("name")
        if not jname:
            raise ModelFileError(path, "a <joint> has no name", element="joint")
        where = f"joint '{jname}'"
        jtype = joint.get("type")
        if jtype in UNSUPPORTED_TYPES:
            raise ModelStructureError(
                path,
                f"a '{jtype}' joint cannot be part of a fixed-base serial chain",
                element=where,
                value=jtype,
            )
        if jtype not in (*MOVING_TYPES, "fixed"):
            raise ModelFileError(
                path,
                "unknown joint type (expected revolute, continuous, prismatic or fixed)",
                element=where,
                value=jtype,
            )
        for tag in ("parent", "child"):
            el = joint.find(tag)
            if el is None or not el.get("link"):
                raise ModelFileError(path, f"a joint needs <{tag} link=...>", element=where)
        origin = joint.find("origin")
        if origin is not None:
            _numbers(path, f"{where} / origin / xyz", origin.get("xyz"), 3, default="0 0 0")
            _numbers(path, f"{where} / origin / rpy", origin.get("rpy"), 3, default="0 0 0")
        axis_el = joint.find("axis")
        if jtype in MOVING_TYPES:
            axis = _numbers(
                path,
                f"{where} / axis",
                None if axis_el is None else axis_el.get("xyz"),
                3,
                default="1 0 0",
            )
            if np.linalg.norm(axis) < 1e-9:
                raise ModelFileError(
                    path,
                    "the joint axis has zero length",
                    element=f"{where} / axis",
                    value=axis_el.get("xyz"),
                )
        limit = joint.find("limit")
        if limit is not None:
            for key in ("lower", "upper", "effort", "velocity"):
                if limit.get(key) is not None:
                    _numbers(path, f"{where} / limit / {key}", limit.get(key), 1, default="0")


def _check_inertia(path, link: str, mass: float, inertia: np.ndarray) -> None:
    where = f"link '{link}' / inertial / inertia"
    if not np.allclose(inertia, inertia.T):
        raise ModelFileError(path, "inertia tensor is not symmetric", element=where)
    eig = np.linalg.eigvalsh(inertia)
    scale = max(float(np.max(np.abs(eig))), 1e-300)
    tol = 1e-12 * scale
    if eig[0] < -tol:
        raise ModelFileError(
            path,
            "inertia tensor is not positive semi-definite (principal moments "
            f"{np.array2string(eig, precision=6)})",
            element=where,
        )
    a, b, c = eig
    if a + b < c - tol:
        raise ModelFileError(
            path,
            "principal moments violate the triangle inequality I1 + I2 >= I3 "
            f"({a:.6g} + {b:.6g} < {c:.6g}): no rigid body has this inertia",
            element=where,
        )
    if mass == 0.0 and scale > 0.0:
        raise ModelFileError(
            path, "a link with zero mass has non-zero rotational inertia", element=where
        )


def _merge(
    parts: list[tuple[float, np.ndarray, np.ndarray]],
) -> tuple[float, np.ndarray, np.ndarray]:
    """Combine (mass, com, inertia about com), all in one frame, into one rigid body."""
    mass = sum(m for m, _, _ in parts)
    if mass == 0.0:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    com = sum(m * c for m, c, _ in parts) / mass
    inertia = np.zeros((3, 3))
    for m, c, i_c in parts:
        d = c - com
        inertia += i_c + m * (d @ d * np.eye(3) - np.outer(d, d))
    return mass, com, inertia


def load_chain(path: str | os.PathLike) -> Chain:
    """Load a fixed-base serial chain from a URDF file.

    Moving joints (revolute, continuous, prismatic) must form one chain; fixed joints may hang
    anywhere, and their child links merge into the body they are welded to, as in Pinocchio.
    A link without ``<inertial>`` is a massless frame. Meshes are not read.

    Args:
        path: the URDF file.

    Returns:
        The chain.

    Raises:
        ModelFileError: the file is missing, not XML, or holds a bad value.
        ModelStructureError: branching moving joints, a loop, several roots, or a floating or
            planar joint.
    """
    import yourdfpy

    path = str(path)
    root, data = parse_xml_safely(path)
    _check_raw_tree(path, root)
    try:
        urdf = yourdfpy.URDF.load(
            io.BytesIO(data),
            build_scene_graph=False,
            load_meshes=False,
            build_collision_scene_graph=False,
            load_collision_meshes=False,
        )
    except (ValueError, TypeError, AttributeError, KeyError, IndexError) as exc:
        raise ModelFileError(path, f"yourdfpy could not read the URDF: {exc}") from None
    robot = urdf.robot
    links = {link.name: link for link in robot.links}
    if len(links) != len(robot.links):
        raise ModelFileError(path, "two links have the same name")
    joints_by_child: dict[str, object] = {}
    children: dict[str, list] = {name: [] for name in links}
    for j in robot.joints:
        for end in (j.parent, j.child):
            if end not in links:
                raise ModelFileError(
                    path,
                    "joint refers to a link that does not exist",
                    element=f"joint '{j.name}'",
                    value=end,
                )
        if j.child in joints_by_child:
            raise ModelStructureError(
                path,
                f"link '{j.child}' is the child of two joints ('{joints_by_child[j.child].name}'"
                f" and '{j.name}'): a kinematic loop",
                element=f"joint '{j.name}'",
            )
        joints_by_child[j.child] = j
        children[j.parent].append(j)
    roots = [name for name in links if name not in joints_by_child]
    if not roots:
        raise ModelStructureError(path, "every link is some joint's child: a kinematic loop")
    if len(roots) > 1:
        raise ModelStructureError(
            path, "the links do not form one tree (several roots)", value=roots
        )
    base = roots[0]

    # Walk the tree: each link gets (owner body index or -1, pose in the owner frame).
    owner: dict[str, tuple[int, np.ndarray]] = {base: (-1, np.eye(4))}
    moving: list = []
    body_of_moving_parent: dict[int, str] = {}
    stack = [base]
    visited = set()
    order: list[str] = []
    while stack:
        name = stack.pop()
        if name in visited:
            raise ModelStructureError(path, "a kinematic loop", element=f"link '{name}'")
        visited.add(name)
        order.append(name)
        body_idx, pose = owner[name]
        for j in children[name]:
            origin = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)
            if j.type == "fixed":
                owner[j.child] = (body_idx, pose @ origin)
            else:
                if body_idx in body_of_moving_parent:
                    raise ModelStructureError(
                        path,
                        "moving joints branch: "
                        f"'{body_of_moving_parent[body_idx]}' and '{j.name}' both move relative "
                        "to the same body; only serial chains are supported",
                        element=f"joint '{j.name}'",
                    )
                body_of_moving_parent[body_idx] = j.name
                moving.append((j, pose @ origin))
                owner[j.child] = (len(moving) - 1, np.eye(4))
        stack.extend(j.child for j in reversed(children[name]))
    if len(visited) != len(links):
        raise ModelStructureError(
            path, "some links are not connected to the root", value=sorted(set(links) - visited)
        )

    # The order of `moving` is the order joints were met; for a chain each body has at most
    # one moving child, so the parent of moving joint i is the body of joint i-1 (or the base).
    joints: list[Joint] = []
    for i, (j, origin) in enumerate(moving):
        parent_body = owner[j.parent][0]
        if parent_body != i - 1:
            raise ModelStructureError(
                path, "moving joints do not form one chain", element=f"joint '{j.name}'"
            )
        axis = np.asarray(j.axis, dtype=float)
        axis = axis / np.linalg.norm(axis)
        lim = j.limit
        lower = upper = effort = velocity = None
        if lim is not None:
            effort, velocity = lim.effort, lim.velocity
            if j.type != "continuous":
                lower, upper = lim.lower, lim.upper
        joints.append(
            Joint(
                name=j.name,
                type=j.type,
                origin=origin,
                axis=axis,
                lower=lower,
                upper=upper,
                effort=effort,
                velocity=velocity,
            )
        )

    parts: dict[int, list] = {i: [] for i in range(-1, len(moving))}
    members: dict[int, list[str]] = {i: [] for i in range(-1, len(moving))}
    for name in order:
        body_idx, pose = owner[name]
        members[body_idx].append(name)
        inertial = links[name].inertial
        if inertial is None or inertial.mass is None:
            continue
        mass = float(inertial.mass)
        inertia = np.asarray(inertial.inertia, dtype=float)
        _check_inertia(path, name, mass, inertia)
        frame = pose @ (np.eye(4) if inertial.origin is None else np.asarray(inertial.origin))
        rot = frame[:3, :3]
        parts[body_idx].append((mass, frame[:3, 3].copy(), rot @ inertia @ rot.T))
    bodies = []
    for i, (j, _) in enumerate(moving):
        mass, com, inertia = _merge(parts[i])
        bodies.append(
            Body(
                name=j.child, mass_kg=mass, com_m=com, inertia_com=inertia, links=tuple(members[i])
            )
        )
    frames = {
        name: Frame(name=name, body=owner[name][0], placement=owner[name][1]) for name in order
    }
    if not joints:
        raise ModelStructureError(path, "the URDF has no moving joint")
    return Chain(
        name=robot.name,
        path=path,
        joints=tuple(joints),
        bodies=tuple(bodies),
        frames=frames,
        base_link=base,
    )
