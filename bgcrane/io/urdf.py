"""Read a URDF serial chain (through yourdfpy) into a typed, validated kinematic description.

:func:`load_chain` checks the raw XML (:mod:`bgcrane.io.urdf_checks`), reads it with yourdfpy,
and does the tree's arithmetic: the depth-first numbering of the moving joints, each link's
owner body and pose, and the fixed links' inertias merged into their bodies. The records it
returns are :mod:`bgcrane.io.chain`'s.
"""

from __future__ import annotations

import io
import os

import numpy as np

from bgcrane.errors import ModelFileError, ModelStructureError
from bgcrane.io.chain import Body, Chain, Frame, Joint
from bgcrane.io.urdf_checks import _check_raw_tree
from bgcrane.io.xmlfile import parse_xml_safely

__all__ = ["load_chain"]


def _find_cycle(path, parent_joint: dict, start: str) -> ModelStructureError:
    """The error for the kinematic loop met by walking up parent joints from ``start``."""
    seen: list[str] = []
    link = start
    while link in parent_joint and link not in seen:
        seen.append(link)
        link = parent_joint[link].parent
    if link in seen:
        cycle = seen[seen.index(link) :]
        joints = [parent_joint[x].name for x in cycle]
        return ModelStructureError(
            path,
            "a kinematic loop through links "
            + " -> ".join(f"'{x}'" for x in [*reversed(cycle), cycle[-1]])
            + f" (joints {joints}); a URDF must be a tree: remove one of these joints",
            element=f"joint '{joints[0]}'",
        )
    return ModelStructureError(
        path, "some links are not connected to the root", element=f"link '{start}'"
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


def _child_order(joints: list) -> list:
    """A link's child joints in the order they are walked: by joint name, as urdfdom (whose
    tree Pinocchio's URDF parser walks) keeps them in a map by name, whatever the file's
    order (tests/test_loader.py holds the joint order to Pinocchio's on a tree)."""
    return sorted(joints, key=lambda j: j.name)


def load_chain(path: str | os.PathLike) -> Chain:
    """Load a fixed-base kinematic tree (a serial chain, or branches) from a URDF file.

    Moving joints (revolute, continuous, prismatic) form a tree, numbered depth first in the
    file's order as Pinocchio numbers them; fixed joints may hang anywhere, and their child
    links merge into the body they are welded to, as in Pinocchio. A link without
    ``<inertial>`` is a massless frame. A ``<mimic>`` joint stays an independent degree of
    freedom (Pinocchio's default); its coupling is recorded in :attr:`Joint.mimic`. Meshes are
    not read. An inertia no body could have (not positive semi-definite, breaking the
    triangle inequality, or without mass) is loaded as written, as Pinocchio loads it:
    :mod:`bgcrane.rigid.plausibility` judges it, and ``validate`` reports it as a failed check.

    Args:
        path: the URDF file.

    Returns:
        The chain.

    Raises:
        ModelFileError: the file is missing, not XML, or holds a bad value.
        ModelStructureError: a loop, several roots, a floating or planar joint, or a mimic
            joint naming a joint that does not move.
    """
    path = str(path)
    root, data = parse_xml_safely(path)
    _check_raw_tree(path, root)
    import yourdfpy  # after the checks: a bad file is refused without the slow import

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
                f" and '{j.name}'): a kinematic loop; a URDF must be a tree, remove one of them",
                element=f"joint '{j.name}'",
            )
        joints_by_child[j.child] = j
        children[j.parent].append(j)
    roots = [name for name in links if name not in joints_by_child]
    if not roots:
        raise _find_cycle(path, joints_by_child, next(iter(links)))
    if len(roots) > 1:
        raise ModelStructureError(
            path, "the links do not form one tree (several roots)", value=roots
        )
    base = roots[0]

    # Walk the tree depth first: each link gets (owner body index or -1, pose in the owner
    # frame); a moving joint is numbered when its child is reached, so that the numbering is
    # depth first (a body before its subtree), as Pinocchio's URDF parser numbers joints.
    owner: dict[str, tuple[int, np.ndarray]] = {base: (-1, np.eye(4))}
    moving: list = []
    stack: list = [(base, None, None)]  # (link, the moving joint reaching it, its origin)
    visited = set()
    order: list[str] = []
    while stack:
        name, via, via_origin = stack.pop()
        if name in visited:
            raise ModelStructureError(path, "a kinematic loop", element=f"link '{name}'")
        visited.add(name)
        order.append(name)
        if via is not None:
            moving.append((via, via_origin))
            owner[name] = (len(moving) - 1, np.eye(4))
        body_idx, pose = owner[name]
        for j in reversed(_child_order(children[name])):  # the first child is popped first
            origin = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)
            if j.type == "fixed":
                owner[j.child] = (body_idx, pose @ origin)
                stack.append((j.child, None, None))
            else:
                stack.append((j.child, j, pose @ origin))
    if len(visited) != len(links):
        raise _find_cycle(path, joints_by_child, min(set(links) - visited))

    # The order of `moving` is depth first (a parent body before its children), the order
    # Pinocchio's URDF parser gives its joints; the parent of moving joint i is the body its
    # parent link is welded to.
    joints: list[Joint] = []
    parents: list[int] = []
    names = {j.name for j, _ in moving}
    for j, origin in moving:
        parents.append(owner[j.parent][0])
        mimic = None
        if getattr(j, "mimic", None) is not None:
            if j.mimic.joint not in names:
                raise ModelStructureError(
                    path,
                    "mimics a joint that is not a moving joint of the URDF",
                    element=f"joint '{j.name}' / mimic",
                    value=j.mimic.joint,
                )
            mult, off = j.mimic.multiplier, j.mimic.offset
            mimic = (j.mimic.joint, 1.0 if mult is None else float(mult),
                     0.0 if off is None else float(off))  # fmt: skip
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
                mimic=mimic,
                damping=float(getattr(j.dynamics, "damping", None) or 0.0),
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
    mass, com, inertia = _merge(parts[-1])
    base_body = Body(
        name=base, mass_kg=mass, com_m=com, inertia_com=inertia, links=tuple(members[-1])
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
        parents=tuple(parents),
        base_body=base_body,
    )
