"""A URDF's links as :mod:`bgcrane.rigid.plausibility` judges them: each link's mass and
inertia as the file writes them (:func:`urdf_link_masses`), its geometry (collision and visual
primitives and meshes, read with trimesh) and kinematic span (:func:`urdf_link_shapes`), and
both judged (:func:`check_urdf`). Reading the file is this module's job; the judging is
:mod:`bgcrane.rigid.plausibility`'s. SI units throughout: masses [kg], lengths [m], inertias
[kg m^2].
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from bgcrane.io.urdf_checks import _check_raw_tree
from bgcrane.io.xmlfile import parse_xml_safely
from bgcrane.rigid.plausibility import (
    LinkMass,
    LinkShape,
    LinkVerdict,
    _thin,
    check_links,
    shape_from_meshes,
)

__all__ = ["MAX_MESH_BYTES", "check_urdf", "urdf_link_masses", "urdf_link_shapes"]


#: Largest mesh file read [bytes]: a robot's part is a few MB (example-robot-data's largest is
#: 29 MB); a larger one is not read (the link is judged on its span, and the report says so),
#: so that a file naming a huge or endless mesh cannot hang the check.
MAX_MESH_BYTES = 64 * 1024 * 1024


def _origin(el) -> np.ndarray:
    """The 4x4 pose of an ``<origin xyz rpy>`` (URDF: fixed-axis roll, pitch, yaw)."""
    t = np.eye(4)
    if el is None:
        return t
    xyz = [float(x) for x in (el.get("xyz") or "0 0 0").split()]
    r, p, y = (float(x) for x in (el.get("rpy") or "0 0 0").split())
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    t[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    t[:3, 3] = xyz
    return t


def urdf_link_masses(path: str | os.PathLike) -> list[LinkMass]:
    """Every URDF link with an ``<inertial>``, as the file gives it (nothing merged).

    Args:
        path: the URDF (read with :func:`bgcrane.io.urdf.parse_xml_safely`; a malformed one is a
            :class:`bgcrane.ModelFileError`).

    Returns:
        The links in file order.
    """
    root, _ = parse_xml_safely(path)
    _check_raw_tree(path, root)
    out = []
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        name = link.get("name", "")
        mass_el = inertial.find("mass")
        mass = float(mass_el.get("value", "0")) if mass_el is not None else 0.0
        tensor = np.zeros((3, 3))
        inertia = inertial.find("inertia")
        if inertia is not None:
            g = {k: float(inertia.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
            tensor = np.array(
                [
                    [g["ixx"], g["ixy"], g["ixz"]],
                    [g["ixy"], g["iyy"], g["iyz"]],
                    [g["ixz"], g["iyz"], g["izz"]],
                ]
            )
        pose = _origin(inertial.find("origin"))
        rot = pose[:3, :3]
        out.append(
            LinkMass(
                name, mass, pose[:3, 3].copy(), rot @ tensor @ rot.T, f"link '{name}' / inertial"
            )
        )
    return out


def _primitive(geom, parts: list, notes: list, resolve) -> None:
    """Append (vertices, volume, centroid, unit-density inertia) of one <geometry>."""
    import trimesh

    child = next(iter(geom), None)
    if child is None:
        return
    tag = child.tag
    mesh = None
    if tag == "box":
        mesh = trimesh.creation.box(extents=[float(x) for x in child.get("size", "0 0 0").split()])
    elif tag == "cylinder":
        mesh = trimesh.creation.cylinder(
            radius=float(child.get("radius", "0")),
            height=float(child.get("length", "0")),
            sections=64,
        )
    elif tag == "sphere":
        mesh = trimesh.creation.icosphere(subdivisions=3, radius=float(child.get("radius", "0")))
    elif tag == "capsule":  # not URDF, but some files carry it
        mesh = trimesh.creation.capsule(
            height=float(child.get("length", "0")), radius=float(child.get("radius", "0"))
        )
    elif tag == "mesh":
        filename = child.get("filename", "")
        target = resolve(filename)
        if target is None:
            notes.append(f"mesh '{filename}' not found")
            return
        size = target.stat().st_size
        if size > MAX_MESH_BYTES:
            notes.append(f"mesh '{filename}' not read: {size} bytes, more than {MAX_MESH_BYTES}")
            return
        try:
            mesh = trimesh.load(target, force="mesh")
        except Exception as exc:
            notes.append(f"mesh '{filename}' not read: {type(exc).__name__}: {exc}"[:200])
            return
        scale = child.get("scale")
        if scale:
            s = [float(x) for x in scale.split()]
            mesh.apply_scale(s if len(s) == 3 else s[0])
    if mesh is None or len(mesh.vertices) == 0:
        return
    parts.append(mesh)


def _resolver(urdf_path: Path):
    """Find a mesh file: relative to the URDF, ``file://``, or ``package://NAME/REST`` with a
    folder NAME (or REST itself) found in the URDF's folder or one above it."""

    def resolve(filename: str) -> Path | None:
        if filename.startswith("file://"):
            p = Path(filename[7:])
            return p if p.is_file() else None
        if filename.startswith("package://"):
            name, _, rest = filename[10:].partition("/")
            for folder in (urdf_path.parent, *urdf_path.parent.parents):
                for cand in (folder / name / rest, folder / rest):
                    if cand.is_file():
                        return cand
                if folder.name == name and (folder / rest).is_file():
                    return folder / rest
            return None
        p = urdf_path.parent / filename
        return p if p.is_file() else None

    return resolve


def urdf_link_shapes(path: str | os.PathLike, *, meshes: bool = True) -> dict[str, LinkShape]:
    """Each URDF link's geometry and span, in its own frame.

    The geometry is the union of its ``<collision>`` and ``<visual>`` shapes for the hull
    and the widths; the uniform-density moments come from the visual shapes (the part as
    drawn), or the collision shapes where there are no visual ones. Meshes are read through
    trimesh (STL, OBJ, and COLLADA with pycollada) with their vertices as written: COLLADA's
    ``<up_axis>`` is ignored, as RViz, MoveIt's geometric_shapes and assimp-based loaders
    present meshes (ros-visualization/rviz#1045, moveit/geometric_shapes#52);
    ``package://NAME/…`` is looked up in the URDF's folder and the folders above it.

    Args:
        path: the URDF.
        meshes: read mesh files (False: primitives only).

    Returns:
        Link name → shape, for every link.
    """
    path = Path(path)
    root, _ = parse_xml_safely(path)
    resolve = _resolver(path)
    children: dict[str, list[np.ndarray]] = {}
    has_parent = set()
    for joint in root.findall("joint"):
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None:
            continue
        children.setdefault(parent.get("link", ""), []).append(_origin(joint.find("origin"))[:3, 3])
        has_parent.add(child.get("link", ""))
    out = {}
    for link in root.findall("link"):
        name = link.get("name", "")
        sets: dict[str, list] = {"collision": [], "visual": []}
        notes: list[str] = []
        for kind in ("collision", "visual"):
            for el in link.findall(kind):
                geom = el.find("geometry")
                if geom is None:
                    continue
                found: list = []
                if not meshes and geom.find("mesh") is not None:
                    continue
                _primitive(geom, found, notes, resolve)
                for mesh in found:
                    mesh.apply_transform(_origin(el.find("origin")))
                sets[kind].extend(found)
        every = sets["collision"] + sets["visual"]
        if notes:  # part of its geometry unread: judged on its span, not on the rest
            notes.append("judged on its span: part of its geometry could not be read")
            every = []
        span = ([np.zeros(3)] if name in has_parent else []) + children.get(name, [])
        span_m = np.array(span, dtype=float).reshape(-1, 3)
        if not every:
            out[name] = LinkShape(np.zeros((0, 3)), None, None, span_m, "", tuple(notes))
            continue
        shape = shape_from_meshes(sets["visual"] or sets["collision"], span_m)
        pts = _thin(np.vstack([np.asarray(m.vertices, dtype=float) for m in every]))
        source = "+".join(k for k in ("collision", "visual") if sets[k])
        out[name] = LinkShape(
            pts, shape.uniform_sigma2, shape.centroid_m, span_m, source, tuple(notes) + shape.notes
        )
    return out


def check_urdf(path: str | os.PathLike, *, meshes: bool = True) -> list[LinkVerdict]:
    """Realizability and plausibility of every link of a URDF with an ``<inertial>``.

    Raises:
        ModelFileError: the file cannot be read.
    """
    return check_links(urdf_link_masses(path), urdf_link_shapes(path, meshes=meshes))
