"""Read an MJCF file with closed kinematic loops into a tree, its closures, springs and motors.

bgcrane reads the file itself (lxml, :func:`bgcrane.io.xmlfile.parse_xml_safely`), never through an
engine, so that the engines' readings of the same file are independent evidence. The subset
read is what a multibody benchmark or a machine with pinned cylinders needs; anything outside
it is refused with the element and the value, never guessed:

* ``<compiler angle>`` (``degree``, MuJoCo's default, or ``radian``), ``inertiafromgeom``
  must not be ``true`` (inertias come from ``<inertial>`` only); ``<option gravity timestep>``
  (MuJoCo's defaults ``0 0 -9.81``, 0.002 s).
* ``<worldbody>``: bodies with ``pos`` and ``quat`` (w x y z), at most one ``<joint>`` each
  (``hinge`` or ``slide``, ``axis``, ``pos``, ``range``; no ``ref``, ``springref``,
  ``stiffness``, ``damping``, ``armature`` or ``frictionloss`` other than 0: the dynamics
  here have none), an explicit ``<inertial pos quat mass diaginertia|fullinertia>``. A body
  without a joint is welded to its parent (its mass merged, its frame kept). A body's joint
  at ``pos`` p becomes the bgcrane body frame (:class:`bgcrane.io.chain.Joint`: the child frame
  is the joint frame at q = 0); the MJCF body frame is kept as a frame of the same name.
* ``<site name pos quat>``: named frames.
* ``<equality>``: ``connect`` (``body1`` ``body2`` ``anchor``: the anchor in body1's frame,
  body2's point the same world point at qpos = 0; or ``site1`` ``site2``) and ``weld``
  (``body1`` ``body2`` ``relpose``; all-zero quaternion, the default: the relative pose at
  qpos = 0; or ``site1`` ``site2``), as MuJoCo defines them. ``solref``/``solimp`` are
  recorded (MuJoCo's softness; the constraints here are rigid). ``active="false"`` ones are
  left out.
* ``<tendon><spatial stiffness springlength damping>`` between exactly two ``<site>``: a
  linear spring-damper.
* ``<actuator><motor joint gear>``: a joint effort gear · ctrl.
* ``<keyframe><key name qpos qvel ctrl>``: initial states.

Geoms are drawn, never weighed. Joints are numbered in the file's depth-first order, which is
MuJoCo's qpos order and Pinocchio's.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bgcrane.errors import ModelFileError, ModelStructureError
from bgcrane.io.chain import Body, Chain, Frame, Joint
from bgcrane.io.tomlfile import finite_number, read_toml
from bgcrane.io.urdf import _merge, load_chain
from bgcrane.io.xmlfile import _mjcf_where, _numbers, parse_xml_safely
from bgcrane.numerics.spatial import axis_rotation

__all__ = ["Closure", "MjcfModel", "Motor", "Spring", "load_mjcf", "load_urdf_with_closures"]

#: Most joints of a loop model: the IFToMM N-four-bar has 81 (its 40 loops' cranks and
#: couplers); above bgcrane.io.urdf_checks' MAX_DOF (64) for URDF trees, whose dM/dq costs n³
#: per state.
MAX_LOOP_DOF = 128
#: MuJoCo's default gravity [m/s²] and timestep [s] (XML reference, ``<option>``).
DEFAULT_GRAVITY_M_S2 = (0.0, 0.0, -9.81)
DEFAULT_TIMESTEP_S = 0.002
#: MuJoCo's default ``solref`` and ``solimp`` of an equality (XML reference).
DEFAULT_SOLREF = (0.02, 1.0)
DEFAULT_SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)
#: Joint attributes whose effect the rigid dynamics here do not have: each must be 0.
_ZERO_JOINT_ATTRIBUTES = ("ref", "springref", "stiffness", "damping", "armature", "frictionloss")
#: Orientation attributes MJCF allows besides ``quat``; this reader takes ``quat`` only.
_OTHER_ORIENTATIONS = ("euler", "axisangle", "xyaxes", "zaxis")


@dataclass(frozen=True)
class Closure:
    """A loop-closure constraint between two bodies of the tree.

    Attributes:
        name: the equality's name (or ``connect 2``, its kind and position).
        kind: ``'point'`` (three equations: the anchors coincide) or ``'frame'`` (six: the
            anchor frames coincide).
        body1, body2: bgcrane body indices (−1: the world).
        anchor1, anchor2: the anchor frames in the bodies' frames, shape (4, 4) (for a point
            only the translation counts).
        solref, solimp: MuJoCo's softness parameters as the file gives them (or defaults).
        element: where it is in the file (for messages).
    """

    name: str
    kind: str
    body1: int
    body2: int
    anchor1: np.ndarray
    anchor2: np.ndarray
    solref: tuple[float, ...] = DEFAULT_SOLREF
    solimp: tuple[float, ...] = DEFAULT_SOLIMP
    element: str = ""

    @property
    def rows(self) -> int:
        """Number of scalar equations (3 or 6)."""
        return 3 if self.kind == "point" else 6


@dataclass(frozen=True)
class Spring:
    """A linear spring-damper between two points (an MJCF spatial tendon between two sites).

    Tension T = k (l − l0) + c l̇ [N], pulling the points together when positive.

    Attributes:
        name: the tendon's name.
        body1, body2: bgcrane body indices (−1: the world).
        point1_m, point2_m: the sites in the bodies' frames [m], shape (3,).
        stiffness_n_m: k [N/m]. rest_length_m: l0 [m]. damping_n_s_m: c [N s/m].
    """

    name: str
    body1: int
    point1_m: np.ndarray
    body2: int
    point2_m: np.ndarray
    stiffness_n_m: float
    rest_length_m: float
    damping_n_s_m: float = 0.0


@dataclass(frozen=True)
class Motor:
    """A joint motor: effort gear · ctrl [N m or N] on one joint.

    Attributes:
        name: the actuator's name. joint: index of the joint. gear: the gear ratio.
    """

    name: str
    joint: int
    gear: float


@dataclass(frozen=True)
class MjcfModel:
    """An MJCF file as a tree with loop closures.

    Attributes:
        path: the file.
        chain: the kinematic tree (bodies, joints, frames: bodies' and sites' names).
        closures: the loop-closure constraints, in file order.
        springs: the spring-dampers, in file order.
        motors: the joint motors, in file order (ctrl index = position).
        gravity_m_s2: gravity [m/s²], shape (3,).
        timestep_s: the file's timestep [s].
        keyframes: name → (qpos (n,), qvel (n,), ctrl (motors,)).
    """

    path: str
    chain: Chain
    closures: tuple[Closure, ...]
    springs: tuple[Spring, ...] = ()
    motors: tuple[Motor, ...] = ()
    gravity_m_s2: np.ndarray = field(default_factory=lambda: np.array(DEFAULT_GRAVITY_M_S2))
    timestep_s: float = DEFAULT_TIMESTEP_S
    keyframes: dict = field(default_factory=dict)

    @property
    def constraint_rows(self) -> int:
        """Number of scalar closure equations m."""
        return sum(c.rows for c in self.closures)


def _quat_matrix(w: float, x: float, y: float, z: float) -> np.ndarray:
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _pose(p: np.ndarray, rot: np.ndarray | None = None) -> np.ndarray:
    out = np.eye(4)
    out[:3, 3] = p
    if rot is not None:
        out[:3, :3] = rot
    return out


class _Reader:
    def __init__(self, path: Path, root):
        self.path = path
        self.root = root
        self.angle_scale = 1.0
        for comp in root.iter("compiler"):
            angle = comp.get("angle")
            if angle is not None:
                if angle not in ("degree", "radian"):
                    self.fail(comp, "angle must be 'degree' or 'radian'", angle, "angle")
                self.angle_scale = 1.0 if angle == "radian" else math.pi / 180.0
            if comp.get("inertiafromgeom") == "true":
                self.fail(
                    comp,
                    "inertiafromgeom='true' makes MuJoCo weigh the geoms; bgcrane reads inertias "
                    "from <inertial> only: give each body one and set it to 'false'",
                    "true",
                    "inertiafromgeom",
                )
        for el in root.iter():
            if not isinstance(el.tag, str):
                continue
            for key in ("class", "childclass"):
                if el.get(key) is not None:
                    self.fail(
                        el,
                        "bgcrane reads the top-level <default> only, not default classes: write "
                        "the class's attributes on the element",
                        el.get(key),
                        key,
                    )
            if (
                el.tag == "default"
                and el.getparent() is not None
                and el.getparent().tag == "default"
            ):
                self.fail(el, "nested <default> classes are not read; write their attributes out")
        self.joint_defaults: dict[str, str] = {}
        self.equality_defaults: dict[str, str] = {}
        for default in root.findall("default"):
            for joint in default.findall("joint"):
                self.joint_defaults.update(joint.attrib)
            for eq in default.findall("equality"):
                self.equality_defaults.update(eq.attrib)

    def fail(self, el, message: str, value=None, attribute: str | None = None):
        where = _mjcf_where(el) + (f" / {attribute}" if attribute else "")
        raise ModelFileError(self.path, message, element=where, value=value)

    def numbers(self, el, key: str, count: int | None, default: str) -> np.ndarray:
        where = _mjcf_where(el) + f" / {key}"
        return _numbers(self.path, where, el.get(key), count, default=default)

    def orientation(self, el) -> np.ndarray:
        for key in _OTHER_ORIENTATIONS:
            if el.get(key) is not None:
                self.fail(
                    el,
                    f"bgcrane reads orientations as 'quat' (w x y z) only; write {key} as a quat",
                    el.get(key),
                    key,
                )
        q = self.numbers(el, "quat", 4, "1 0 0 0")
        if not np.linalg.norm(q) > 0:
            self.fail(el, "a quaternion must not be zero", el.get("quat"), "quat")
        return _quat_matrix(*q)

    def placement(self, el) -> np.ndarray:
        return _pose(self.numbers(el, "pos", 3, "0 0 0"), self.orientation(el))


def load_mjcf(path: str | os.PathLike) -> MjcfModel:
    """Read an MJCF file (the subset of this module's docstring) into a tree with closures.

    Args:
        path: the MJCF file.

    Returns:
        The model.

    Raises:
        ModelFileError: the file is missing, not MJCF, holds a bad value, or uses what this
            reader does not read (named with its element and value).
        ModelStructureError: no moving joint, a free or ball joint, more than one joint in a
            body, or a closure naming a body or site that does not exist.
    """
    path = Path(path)
    root, _ = parse_xml_safely(path, kind="MJCF")
    rd = _Reader(path, root)
    gravity = np.array(DEFAULT_GRAVITY_M_S2)
    timestep = DEFAULT_TIMESTEP_S
    for opt in root.findall("option"):
        if opt.get("gravity") is not None:
            gravity = rd.numbers(opt, "gravity", 3, "")
        if opt.get("timestep") is not None:
            timestep = float(rd.numbers(opt, "timestep", 1, "")[0])
            if not timestep > 0:
                rd.fail(opt, "the timestep must be positive", opt.get("timestep"), "timestep")
    worlds = root.findall("worldbody")
    if len(worlds) != 1:
        rd.fail(root, "an MJCF file needs exactly one <worldbody>", len(worlds))
    for el in worlds[0].iter():
        if isinstance(el.tag, str) and el.tag == "frame":
            rd.fail(el, "bgcrane does not read <frame> elements; write the poses on the bodies")

    joints: list[Joint] = []
    parents: list[int] = []
    parts: dict[int, list] = {-1: []}
    members: dict[int, list[str]] = {-1: []}
    body_of: dict[str, tuple[int, np.ndarray]] = {"world": (-1, np.eye(4))}
    frames: dict[str, Frame] = {"world": Frame("world", -1, np.eye(4))}
    sites: dict[str, tuple[int, np.ndarray]] = {}
    names: list[str] = []

    def add_frame(el, name: str, body: int, placement: np.ndarray) -> None:
        if name in frames:
            rd.fail(el, f"two frames named '{name}' (bodies and sites share one namespace here)")
        frames[name] = Frame(name, body, placement)

    def walk(el, owner: int, pose: np.ndarray) -> None:
        """``pose``: the MJCF body frame of ``el``'s parent in bgcrane body ``owner``'s frame."""
        for child in el:
            if not isinstance(child.tag, str):
                continue
            if child.tag == "site":
                name = child.get("name")
                placement = pose @ rd.placement(child)
                if name:
                    add_frame(child, name, owner, placement)
                    sites[name] = (owner, placement)
            elif child.tag in ("freejoint",) or (
                child.tag == "joint" and child.get("type", "hinge") in ("free", "ball")
            ):
                raise ModelStructureError(
                    path,
                    "a free or ball joint: bgcrane's loop models have a fixed base and 1-DOF "
                    "joints (hinge, slide)",
                    element=_mjcf_where(child),
                )
            elif child.tag == "body":
                body(child, owner, pose)

    def body(el, parent: int, parent_pose: np.ndarray) -> None:
        name = el.get("name") or f"body{len(names)}"
        names.append(name)
        local = parent_pose @ rd.placement(el)  # this MJCF body frame in the parent's frame
        own = [j for j in el if isinstance(j.tag, str) and j.tag in ("joint", "freejoint")]
        if len(own) > 1:
            raise ModelStructureError(
                path,
                "more than one joint in a body; bgcrane reads one joint per body (nest bodies)",
                element=_mjcf_where(el),
            )
        if own and own[0].tag == "joint" and own[0].get("type", "hinge") in ("hinge", "slide"):
            j = own[0]
            attrs = {**rd.joint_defaults, **j.attrib}
            jtype = attrs.get("type", "hinge")
            for key in _ZERO_JOINT_ATTRIBUTES:
                if key in attrs:
                    values = _numbers(
                        path, _mjcf_where(j) + f" / {key}", attrs[key], None, default="0"
                    )
                    if np.any(values != 0):
                        rd.fail(
                            j,
                            f"bgcrane's dynamics have no joint {key}; write 0 or leave it out",
                            attrs[key],
                            key,
                        )
            jpos = _numbers(path, _mjcf_where(j) + " / pos", attrs.get("pos"), 3, default="0 0 0")
            axis = _numbers(path, _mjcf_where(j) + " / axis", attrs.get("axis"), 3, default="0 0 1")
            if not np.linalg.norm(axis) > 0:
                rd.fail(j, "a joint axis must not be zero", attrs.get("axis"), "axis")
            lower = upper = None
            if attrs.get("range") is not None and attrs.get("limited", "auto") != "false":
                lo, hi = _numbers(path, _mjcf_where(j) + " / range", attrs["range"], 2, default="")
                scale = rd.angle_scale if jtype == "hinge" else 1.0
                lower, upper = lo * scale, hi * scale
            if len(joints) >= MAX_LOOP_DOF:
                rd.fail(j, f"more than {MAX_LOOP_DOF} joints")
            idx = len(joints)
            joint_frame = local @ _pose(jpos)  # bgcrane's body frame = the joint frame
            joints.append(
                Joint(
                    name=j.get("name") or f"joint{idx}",
                    type="revolute" if jtype == "hinge" else "prismatic",
                    origin=joint_frame,
                    axis=axis / np.linalg.norm(axis),
                    lower=lower,
                    upper=upper,
                )
            )
            parents.append(parent)
            parts[idx] = []
            members[idx] = []
            owner, pose = idx, _pose(-jpos)
        elif own:
            raise ModelStructureError(
                path,
                "a free or ball joint: bgcrane's loop models have a fixed base and 1-DOF joints "
                "(hinge, slide)",
                element=_mjcf_where(own[0]),
            )
        else:
            owner, pose = parent, local
        members[owner].append(name)
        add_frame(el, name, owner, pose)
        body_of[name] = (owner, pose)
        inertials = el.findall("inertial")
        if inertials:
            inr = inertials[0]
            mass = float(rd.numbers(inr, "mass", 1, "")[0])
            if mass < 0:
                rd.fail(inr, "a mass must not be negative", inr.get("mass"), "mass")
            frame = pose @ rd.placement(inr)
            if inr.get("fullinertia") is not None:
                ixx, iyy, izz, ixy, ixz, iyz = rd.numbers(inr, "fullinertia", 6, "")
                tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
            elif inr.get("diaginertia") is not None:
                tensor = np.diag(rd.numbers(inr, "diaginertia", 3, ""))
            else:
                rd.fail(inr, "an <inertial> needs diaginertia or fullinertia")
            rot = frame[:3, :3]
            parts[owner].append((mass, frame[:3, 3].copy(), rot @ tensor @ rot.T))
        elif own:
            rd.fail(
                el,
                "a moving body needs an explicit <inertial>: bgcrane never weighs geoms "
                "(MuJoCo would, Pinocchio would not: the engines would disagree)",
            )
        walk(el, owner, pose)

    walk(worlds[0], -1, np.eye(4))
    if not joints:
        raise ModelStructureError(path, "the MJCF has no moving joint (hinge or slide)")
    bodies = []
    for i in range(len(joints)):
        mass, com, inertia = _merge(parts[i])
        bodies.append(Body(name=members[i][0], mass_kg=mass, com_m=com, inertia_com=inertia,
                           links=tuple(members[i])))  # fmt: skip
    mass, com, inertia = _merge(parts[-1])
    chain = Chain(
        name=root.get("model") or path.stem,
        path=str(path),
        joints=tuple(joints),
        bodies=tuple(bodies),
        frames=frames,
        base_link="world",
        parents=tuple(parents),
        base_body=Body("world", mass, com, inertia, tuple(members[-1])),
    )
    closures = _closures(rd, chain, body_of, sites)
    springs = _springs(rd, sites)
    motors = _motors(rd, chain)
    keyframes = _keyframes(rd, chain.dof, len(motors))
    return MjcfModel(
        path=str(path),
        chain=chain,
        closures=tuple(closures),
        springs=tuple(springs),
        motors=tuple(motors),
        gravity_m_s2=gravity,
        timestep_s=timestep,
        keyframes=keyframes,
    )


def _world_pose(chain: Chain, body: int, q0: np.ndarray) -> np.ndarray:
    """World pose of bgcrane body ``body`` at configuration q0, shape (4, 4)."""
    poses: list[np.ndarray] = []
    for i, jt in enumerate(chain.joints):
        parent = np.eye(4) if chain.parents[i] < 0 else poses[chain.parents[i]]
        motion = np.eye(4)
        if jt.is_revolute:
            motion[:3, :3] = axis_rotation(jt.axis, np.array([q0[i]]))[0]
        else:
            motion[:3, 3] = jt.axis * q0[i]
        poses.append(parent @ jt.origin @ motion)
    return np.eye(4) if body < 0 else poses[body]


def _closures(rd: _Reader, chain: Chain, body_of: dict, sites: dict) -> list[Closure]:
    out: list[Closure] = []
    q0 = np.zeros(chain.dof)
    for eq in rd.root.iter("equality"):
        for k, el in enumerate(c for c in eq if isinstance(c.tag, str)):
            if el.tag not in ("connect", "weld"):
                rd.fail(el, "bgcrane reads <connect> and <weld> equalities only", el.tag)
            if el.get("active", "true") == "false":
                continue
            kind = "point" if el.tag == "connect" else "frame"
            soft = {
                "solref": " ".join(map(str, DEFAULT_SOLREF)),
                "solimp": " ".join(map(str, DEFAULT_SOLIMP)),
                **rd.equality_defaults,
            }
            solref = tuple(rd.numbers(el, "solref", 2, soft["solref"]))
            solimp = tuple(rd.numbers(el, "solimp", None, soft["solimp"]))
            if el.get("site1") is not None or el.get("site2") is not None:
                ends = []
                for key in ("site1", "site2"):
                    name = el.get(key)
                    if name not in sites:
                        raise ModelStructureError(rd.path, "no site of this name",
                                                  element=_mjcf_where(el) + f" / {key}",
                                                  value=name)  # fmt: skip
                    ends.append(sites[name])
                (b1, a1), (b2, a2) = ends
            else:
                ends = []
                for key in ("body1", "body2"):
                    name = el.get(key, "world" if key == "body2" else None)
                    if name not in body_of:
                        raise ModelStructureError(rd.path, "no body of this name",
                                                  element=_mjcf_where(el) + f" / {key}",
                                                  value=name)  # fmt: skip
                    ends.append(body_of[name])
                (b1, f1), (b2, f2) = ends  # the MJCF body frames in bgcrane body frames
                w1 = _world_pose(chain, b1, q0) @ f1
                w2 = _world_pose(chain, b2, q0) @ f2
                if kind == "point":
                    anchor = rd.numbers(el, "anchor", 3, "0 0 0")
                    a1 = f1 @ _pose(anchor)
                    world = w1 @ _pose(anchor)
                    a2 = f2 @ np.linalg.inv(w2) @ world
                else:
                    rel = rd.numbers(el, "relpose", 7, "0 1 0 0 0 0 0")
                    if np.all(rel[3:] == 0):  # MuJoCo: the relative pose at qpos0
                        rel_pose = np.linalg.inv(w1) @ w2
                    else:
                        rel_pose = _pose(rel[:3], _quat_matrix(*rel[3:]))
                    anchor = rd.numbers(el, "anchor", 3, "0 0 0")  # a point of body2
                    a2 = f2 @ _pose(anchor)
                    a1 = f1 @ rel_pose @ _pose(anchor)
            if b1 == b2:
                rd.fail(el, "a closure between a body and itself (or bodies welded together)")
            out.append(
                Closure(
                    name=el.get("name") or f"{el.tag} {k}",
                    kind=kind,
                    body1=b1,
                    body2=b2,
                    anchor1=a1,
                    anchor2=a2,
                    solref=solref,
                    solimp=solimp,
                    element=_mjcf_where(el),
                )
            )
    return out


def _springs(rd: _Reader, sites: dict) -> list[Spring]:
    out: list[Spring] = []
    for tendon in rd.root.iter("tendon"):
        for el in tendon:
            if not isinstance(el.tag, str):
                continue
            if el.tag != "spatial":
                rd.fail(el, "bgcrane reads spatial tendons between two sites only", el.tag)
            path = [c for c in el if isinstance(c.tag, str)]
            if len(path) != 2 or any(c.tag != "site" for c in path):
                rd.fail(el, "a tendon here runs straight between exactly two <site>s")
            ends = []
            for c in path:
                if c.get("site") not in sites:
                    rd.fail(c, "no site of this name", c.get("site"), "site")
                ends.append(sites[c.get("site")])
            stiffness = float(rd.numbers(el, "stiffness", 1, "0")[0])
            damping = float(rd.numbers(el, "damping", 1, "0")[0])
            rest = rd.numbers(el, "springlength", None, "-1")
            if rest.size == 2 and rest[0] != rest[1]:
                rd.fail(
                    el,
                    "a dead band (two different spring lengths) is not a linear spring",
                    el.get("springlength"),
                    "springlength",
                )
            if stiffness == 0 and damping == 0:
                continue  # a length only (drawn, or driven by an actuator bgcrane refuses)
            if rest[0] < 0:
                message = (
                    "a spring needs its springlength (MuJoCo's -1, the length at qpos0, is not "
                    "read here)"
                )
                rd.fail(el, message, el.get("springlength"), "springlength")
            (b1, p1), (b2, p2) = ends
            out.append(
                Spring(
                    name=el.get("name") or f"tendon {len(out)}",
                    body1=b1,
                    point1_m=p1[:3, 3].copy(),
                    body2=b2,
                    point2_m=p2[:3, 3].copy(),
                    stiffness_n_m=stiffness,
                    rest_length_m=float(rest[0]),
                    damping_n_s_m=damping,
                )
            )
    return out


def _motors(rd: _Reader, chain: Chain) -> list[Motor]:
    out: list[Motor] = []
    index = {j.name: i for i, j in enumerate(chain.joints)}
    for act in rd.root.iter("actuator"):
        for el in act:
            if not isinstance(el.tag, str):
                continue
            if el.tag != "motor" or el.get("joint") is None:
                rd.fail(el, "bgcrane reads <motor joint=...> actuators only", el.tag)
            if el.get("joint") not in index:
                rd.fail(el, "no joint of this name", el.get("joint"), "joint")
            gear = rd.numbers(el, "gear", None, "1")
            out.append(Motor(el.get("name") or f"motor {len(out)}", index[el.get("joint")],
                             float(gear[0])))  # fmt: skip
    return out


def _keyframes(rd: _Reader, n: int, nu: int) -> dict:
    out: dict = {}
    for kf in rd.root.iter("keyframe"):
        for k, el in enumerate(c for c in kf if isinstance(c.tag, str) and c.tag == "key"):
            name = el.get("name") or f"key {k}"
            qpos = rd.numbers(el, "qpos", n, " ".join(["0"] * n))
            qvel = rd.numbers(el, "qvel", n, " ".join(["0"] * n))
            ctrl = rd.numbers(el, "ctrl", nu, " ".join(["0"] * nu)) if nu else np.zeros(0)
            out[name] = (qpos, qvel, ctrl)
    return out


def load_urdf_with_closures(
    urdf: str | os.PathLike, closures: str | os.PathLike, *, gravity_m_s2=DEFAULT_GRAVITY_M_S2
) -> MjcfModel:
    """A URDF tree closed by the loops a TOML file lists (a URDF cannot hold a loop).

    The TOML holds one ``[[closure]]`` table per loop::

        [[closure]]
        name = "close"           # optional
        kind = "point"           # or "frame"
        link1 = "coupler"        # a URDF link ("world": the fixed base)
        link2 = "rocker"
        anchor1_m = [2.5, 0, 0]  # the point (or frame origin) in link1's frame [m]

    As MJCF's ``connect`` and ``weld`` do, the anchor on link2 is the same world point (for a
    frame: the same pose) with every joint at 0, so the URDF must be assembled at q = 0.

    Returns:
        The tree and its closures (no springs, motors or keyframes; the URDF's gravity,
        Pinocchio's default unless given).

    Raises:
        ModelFileError: the TOML is missing, not TOML, names a link the URDF does not have, or
            a kind other than point and frame.
    """
    chain = load_chain(urdf)
    data = read_toml(closures, "closures file")
    tables = data.get("closure", [])
    if not isinstance(tables, list) or not tables:
        raise ModelFileError(
            closures, "a closures file needs [[closure]] tables", element="closure"
        )
    q0 = np.zeros(chain.dof)
    out = []
    for k, table in enumerate(tables):
        where = f"closure {k + 1}"
        kind = table.get("kind")
        if kind not in ("point", "frame"):
            raise ModelFileError(closures, "kind must be 'point' or 'frame'",
                                 element=f"{where} / kind", value=kind)  # fmt: skip
        ends = []
        for key in ("link1", "link2"):
            name = table.get(key)
            if name == "world":
                ends.append((-1, np.eye(4)))
            elif name in chain.frames:
                fr = chain.frames[name]
                ends.append((fr.body, fr.placement))
            else:
                raise ModelFileError(closures, "no link of this name in the URDF",
                                     element=f"{where} / {key}", value=name)  # fmt: skip
        anchor = table.get("anchor1_m", [0.0, 0.0, 0.0])
        if (not isinstance(anchor, list) or len(anchor) != 3
                or not all(finite_number(x) for x in anchor)):  # fmt: skip
            raise ModelFileError(closures, "anchor1_m must be three finite numbers [m]",
                                 element=f"{where} / anchor1_m", value=anchor)  # fmt: skip
        (b1, f1), (b2, _) = ends  # link2's anchor: in body2's frame, from the world point
        if b1 == b2:
            raise ModelFileError(closures, "the two links are one body (welded together)",
                                 element=where)  # fmt: skip
        a1 = f1 @ _pose(np.array(anchor, dtype=float))
        world = _world_pose(chain, b1, q0) @ a1
        a2 = np.linalg.inv(_world_pose(chain, b2, q0)) @ world
        out.append(Closure(name=str(table.get("name", where)), kind=kind, body1=b1, body2=b2,
                           anchor1=a1, anchor2=a2, element=where))  # fmt: skip
    return MjcfModel(
        path=str(urdf),
        chain=chain,
        closures=tuple(out),
        gravity_m_s2=np.array(gravity_m_s2, dtype=float),
    )
