"""Ground truth for bgcrane.rigid.plausibility (issue 38, part 3): links of known shape and exact
inertia, correct and with each kind of planted error, judged against their geometry and
against their kinematic span alone; prints the false-alarm and miss rates.

Usage: ``python tools/inertia_study.py [--links N] [--seed S]``.

The links (:func:`make_link`), each drawn from a seeded numpy generator:

* shapes: a solid box, a solid cylinder (rod or disc), a thick-walled and a thin-walled tube,
  an L of two boxes, a thin-walled box (six slabs), and two mesh links: a cylinder with a box
  on its end (one concatenated mesh) and the convex hull of random points. The primitives'
  inertias are closed forms (parallel-axis combined for the compound ones); the mesh links'
  come from trimesh's mass properties of the mesh, scaled to the link's mass;
* sizes: the longest dimension log-uniform in [0.02, 2] m, aspect ratios (longest over
  shortest) log-uniform in [1, 20], a quarter of the boxes with a square section; masses
  log-uniform in [1e-3, 1e3] kg;
* mass: 30 % uniform; the rest a uniform structure carrying point masses of a fraction f,
  uniform in [0, 0.5], of the link's mass: at the structure's centroid, near one end on its
  axis, split between both ends (two motors), or anywhere inside its envelope. Half the
  tubes and thin-walled boxes are drawn with their solid envelope as the geometry (a
  collision cylinder around a hollow part); a fifth of the other links with their geometry
  shrunk about its centroid by a factor uniform in [0.9, 1] (a collision shape drawn inside
  the part);
* pose: the link's joint near one end of the shape (inset up to 10 % of its length, off the
  axis up to 40 % of the half-section), a child joint near the other; the shape rotated in
  the link frame by one of the 24 rotations of the cube (half the links: the shape along the
  link's axes, as most files draw it) or by a uniformly random rotation (the other half),
  and placed so that the joint is the link frame's origin.

The planted errors (:data:`ERRORS`): two axes of the tensor exchanged (rows and columns),
the tensor about the joint instead of the centre of mass, the mass off by a factor with the
inertia unchanged, the inertia in kg mm^2 or g mm^2, the tensor in the shape's own axes (the
pose's rotation not applied) or rotated twice, and the whole inertial (centre of mass and
tensor) in the shape's own axes. An error that changes the link by less than
:data:`INVISIBLE` (the tensor relative, Frobenius norm; the centre of mass over the shape's
length) describes the same body (two equal axes exchanged, a rotation about a symmetry axis)
and is counted apart, not as a miss.

A link is flagged when :func:`bgcrane.rigid.plausibility.realizability` fails or
:func:`bgcrane.rigid.plausibility.plausibility` gives any reason. The false-alarm rate is the
share of correct links flagged; the miss rate of an error kind the share of its visible cases
not flagged. Both are counted with the geometry (the shape's trimesh mesh in the link frame,
:func:`bgcrane.rigid.plausibility.shape_from_meshes`) and with the span only (no geometry; the joint
and the child joint).
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
import time
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
import trimesh

from bgcrane.rigid.plausibility import (
    LinkMass,
    LinkShape,
    plausibility,
    realizability,
    shape_from_meshes,
)

#: Segments of the generated cylinders and tubes (the closed forms are of the true circle:
#: the 64-gon's moments per unit mass differ by 0.16 %, (2 + cos(2π/64)) / 3 − 1).
SECTIONS = 64
#: An error that changes the inertia tensor by less than this, relative (Frobenius norm), is
#: invisible: it describes the same body (two equal principal moments exchanged, a rotation
#: about an axis of symmetry).
INVISIBLE = 0.01
#: The shape kinds, drawn with equal probability.
SHAPES = ("box", "cylinder", "tube_thick", "tube_thin", "L", "box_shell", "compound", "hull")
#: The planted errors: name → what it does.
ERRORS = {
    "swap_xy": "axes x and y of the tensor exchanged",
    "swap_yz": "axes y and z of the tensor exchanged",
    "swap_xz": "axes x and z of the tensor exchanged",
    "about_joint": "tensor about the joint (link origin), not the centre of mass",
    "mass_x10": "mass ×10, inertia unchanged",
    "mass_x1000": "mass ×1000 (grams as kilograms), inertia unchanged",
    "mass_div10": "mass ÷10, inertia unchanged",
    "mass_div1000": "mass ÷1000, inertia unchanged",
    "inertia_kgmm2": "inertia in kg mm^2 (×1e6)",
    "inertia_gmm2": "inertia in g mm^2 (×1e9)",
    "rot_not_applied": "tensor in the shape's own axes (the pose's rotation not applied)",
    "rot_twice": "the pose's rotation applied twice",
    "inertial_not_rotated": "centre of mass (from the joint) and tensor in the shape's own axes",
}
#: Errors that leave the mass and scale alone and may describe the same body.
TENSOR_ERRORS = (
    "swap_xy",
    "swap_yz",
    "swap_xz",
    "about_joint",
    "rot_not_applied",
    "rot_twice",
    "inertial_not_rotated",
)
#: Reason text → the criterion it names.
CRITERIA = (
    ("outside the link's geometry", "hull"),
    ("more than half the geometry's width", "popoviciu"),
    ("gathered far more", "rho_min"),
    ("spread along other axes", "spread_ratio"),
    ("cannot reach", "reach"),
)
CONTEXTS = ("geometry", "span")


# --- exact mass properties ------------------------------------------------------------------


@dataclass(frozen=True)
class Body:
    """A rigid mass distribution: mass [kg], centroid [m], inertia about it [kg m^2]."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


def parallel_axis(mass: float, d: np.ndarray) -> np.ndarray:
    """The inertia of a point mass at offset d: m (|d|² 1 − d dᵀ) [kg m^2]."""
    d = np.asarray(d, dtype=float)
    return mass * (float(d @ d) * np.eye(3) - np.outer(d, d))


def combine(bodies: list[Body]) -> Body:
    """The bodies as one: total mass, common centroid, inertia about it (parallel axis)."""
    mass = sum(b.mass for b in bodies)
    com = sum(b.mass * b.com for b in bodies) / mass
    inertia = sum(b.inertia + parallel_axis(b.mass, b.com - com) for b in bodies)
    return Body(mass, com, inertia)


def moved(body: Body, rot: np.ndarray, offset: np.ndarray) -> Body:
    """The body after x → rot x + offset."""
    return Body(body.mass, rot @ body.com + offset, rot @ body.inertia @ rot.T)


def box_inertia(mass: float, extents) -> np.ndarray:
    """Solid box about its centre, edges along the axes: m/12 (b² + c², a² + c², a² + b²)."""
    a, b, c = (float(x) for x in extents)
    return mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


def cylinder_inertia(mass: float, radius: float, length: float) -> np.ndarray:
    """Solid cylinder about its centre, axis z: m (3r² + L²)/12 across, m r²/2 along."""
    across = mass * (3.0 * radius**2 + length**2) / 12.0
    return np.diag([across, across, mass * radius**2 / 2.0])


def tube_inertia(mass: float, r_in: float, r_out: float, length: float) -> np.ndarray:
    """Hollow tube about its centre, axis z: m (3(ri² + ro²) + L²)/12 across, m (ri² + ro²)/2
    along."""
    r2 = r_in**2 + r_out**2
    across = mass * (3.0 * r2 + length**2) / 12.0
    return np.diag([across, across, mass * r2 / 2.0])


def mesh_body(mesh: trimesh.Trimesh, mass: float) -> Body:
    """A closed mesh filled uniformly, scaled to a mass (trimesh's mass properties)."""
    vol = float(mesh.volume)
    return Body(
        mass,
        np.asarray(mesh.center_mass, dtype=float),
        np.asarray(mesh.moment_inertia, dtype=float) * (mass / vol),
    )


# --- shapes ---------------------------------------------------------------------------------


@dataclass
class Shape:
    """A shape in its own frame (its axis along z, from z ≈ 0 to its length).

    Attributes:
        kind: one of :data:`SHAPES`.
        parts: (volume [m^3], centroid, inertia per unit mass about it) of each solid piece.
        meshes: its trimesh meshes (the geometry a file would draw).
        envelope: the meshes of its solid envelope (hollow shapes), or None.
        ends: the joint end and the child end, shape (2, 3).
        length: its extent along its axis [m].
        lateral: half-extents across its axis at its ends (x, y) [m], for the joints' offsets.
        inside: random points inside its envelope, rng → (3,).
    """

    kind: str
    parts: list[tuple[float, np.ndarray, np.ndarray]]
    meshes: list
    envelope: list | None
    ends: np.ndarray
    length: float
    lateral: np.ndarray
    inside: object = field(repr=False, default=None)

    def body(self, mass: float) -> Body:
        """The shape filled uniformly with a mass."""
        vol = sum(p[0] for p in self.parts)
        return combine([Body(mass * v / vol, c, mass * v / vol * i) for v, c, i in self.parts])


def _box_part(extents, centre) -> tuple[float, np.ndarray, np.ndarray]:
    e = np.asarray(extents, dtype=float)
    return float(np.prod(e)), np.asarray(centre, dtype=float), box_inertia(1.0, e)


def _box_mesh(extents, centre) -> trimesh.Trimesh:
    mesh = trimesh.creation.box(extents=np.asarray(extents, dtype=float))
    mesh.apply_translation(centre)
    return mesh


def _in_box(rng, extents, centre) -> np.ndarray:
    return np.asarray(centre) + (rng.random(3) - 0.5) * np.asarray(extents)


def _in_cylinder(rng, radius, length) -> np.ndarray:
    r = math.sqrt(rng.uniform(0.0, radius**2))
    a = rng.uniform(0.0, 2.0 * math.pi)
    return np.array([r * math.cos(a), r * math.sin(a), rng.uniform(0.0, length)])


def _loguniform(rng, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def _section(rng, size: float) -> tuple[float, float]:
    """Two sides across a box of length size: aspect length/thinnest log-uniform in [1, 20],
    the other side the same (a quarter of the boxes) or between."""
    thin = size / _loguniform(rng, 1.0, 20.0)
    wide = thin if rng.random() < 0.25 else _loguniform(rng, thin, size)
    return (wide, thin) if rng.random() < 0.5 else (thin, wide)


def _round(rng, size: float) -> tuple[float, float]:
    """(radius, length) of a rod (three quarters) or a disc, aspect in [1, 20]."""
    aspect = _loguniform(rng, 1.0, 20.0)
    if rng.random() < 0.75:
        return size / (2.0 * aspect), size
    return size / 2.0, size / aspect


def box_shape(w: float, h: float, length: float) -> Shape:
    """A solid box w × h × length, its length along z from 0."""
    ext, c = (w, h, length), (0.0, 0.0, length / 2)
    return Shape(
        "box",
        [_box_part(ext, c)],
        [_box_mesh(ext, c)],
        None,
        np.array([[0.0, 0.0, 0.0], [0.0, 0.0, length]]),
        length,
        np.array([w / 2, h / 2]),
        lambda g: _in_box(g, ext, c),
    )


def round_shape(r: float, length: float, r_in: float = 0.0, kind: str = "") -> Shape:
    """A solid cylinder (r_in = 0) or a tube, its axis z from 0 to length."""
    z = np.array([0.0, 0.0, 1.0])
    solid = trimesh.creation.cylinder(radius=r, height=length, sections=SECTIONS)
    solid.apply_translation(0.5 * length * z)
    if r_in == 0:
        part = (math.pi * r * r * length, 0.5 * length * z, cylinder_inertia(1.0, r, length))
        mesh, envelope = solid, None
    else:
        part = (
            math.pi * (r * r - r_in * r_in) * length,
            0.5 * length * z,
            tube_inertia(1.0, r_in, r, length),
        )
        mesh = trimesh.creation.annulus(r_min=r_in, r_max=r, height=length, sections=SECTIONS)
        mesh.apply_translation(0.5 * length * z)
        envelope = [solid]
    return Shape(
        kind or ("cylinder" if r_in == 0 else "tube"),
        [part],
        [mesh],
        envelope,
        np.array([[0.0, 0.0, 0.0], length * z]),
        length,
        np.array([r, r]) / math.sqrt(2.0),
        lambda g: _in_cylinder(g, r, length),
    )


def l_shape(t1: float, t2: float, l1: float, l2: float) -> Shape:
    """Two boxes t1 × t2 in section: one along z from 0 to l1, one along +x from its top,
    beside it; the joints at the free ends."""
    e1, c1 = (t1, t2, l1), (0.0, 0.0, l1 / 2)
    e2, c2 = (l2, t2, t1), (t1 / 2 + l2 / 2, 0.0, l1 - t1 / 2)
    v1, v2 = float(np.prod(e1)), float(np.prod(e2))

    def inside(g):
        return _in_box(g, e1, c1) if g.random() < v1 / (v1 + v2) else _in_box(g, e2, c2)

    return Shape(
        "L",
        [_box_part(e1, c1), _box_part(e2, c2)],
        [_box_mesh(e1, c1), _box_mesh(e2, c2)],
        None,
        np.array([[0.0, 0.0, 0.0], [t1 / 2 + l2, 0.0, l1 - t1 / 2]]),
        l1,
        np.array([t1 / 2, t2 / 2]),
        inside,
    )


def box_shell_shape(w: float, h: float, length: float, wall: float) -> Shape:
    """A closed thin-walled box (six slabs of thickness wall), its length along z from 0."""
    slabs = []
    for s in (-1, 1):
        slabs.append(((w, h, wall), (0, 0, length / 2 + s * (length / 2 - wall / 2))))
        slabs.append(((wall, h, length - 2 * wall), (s * (w / 2 - wall / 2), 0, length / 2)))
        slabs.append(
            ((w - 2 * wall, wall, length - 2 * wall), (0, s * (h / 2 - wall / 2), length / 2))
        )
    ext, c = (w, h, length), (0.0, 0.0, length / 2)
    return Shape(
        "box_shell",
        [_box_part(e, cc) for e, cc in slabs],
        [_box_mesh(e, cc) for e, cc in slabs],
        [_box_mesh(ext, c)],
        np.array([[0.0, 0.0, 0.0], [0.0, 0.0, length]]),
        length,
        np.array([w / 2, h / 2]),
        lambda g: _in_box(g, ext, c),
    )


def compound_shape(r: float, l1: float, box: tuple[float, float, float]) -> Shape:
    """A mesh link: a cylinder (radius r, z from 0 to l1) with a box on its end, one
    concatenated mesh; its inertia from trimesh's mass properties."""
    cyl = trimesh.creation.cylinder(radius=r, height=l1, sections=SECTIONS)
    cyl.apply_translation([0, 0, l1 / 2])
    cb = (0.0, 0.0, l1 + box[2] / 2)
    mesh = trimesh.util.concatenate([cyl, _box_mesh(box, cb)])
    vol = float(mesh.volume)
    part = (vol, np.asarray(mesh.center_mass, float), np.asarray(mesh.moment_inertia) / vol)
    vc = float(cyl.volume)

    def inside(g):
        if g.random() < vc / vol:
            return _in_cylinder(g, r * math.cos(math.pi / SECTIONS), l1)
        return _in_box(g, box, cb)

    length = l1 + box[2]
    return Shape(
        "compound",
        [part],
        [mesh],
        None,
        np.array([[0.0, 0.0, 0.0], [0.0, 0.0, length]]),
        length,
        np.array([min(r, box[0] / 2), min(r, box[1] / 2)]) / math.sqrt(2.0),
        inside,
    )


def hull_shape(points: np.ndarray) -> Shape:
    """A mesh link: the convex hull of points, its joints at the vertices lowest and highest
    in z; its inertia from trimesh's mass properties."""
    mesh = trimesh.convex.convex_hull(np.asarray(points, dtype=float))
    vol = float(mesh.volume)
    part = (vol, np.asarray(mesh.center_mass, float), np.asarray(mesh.moment_inertia) / vol)
    verts = np.asarray(mesh.vertices, dtype=float)
    ends = verts[[int(np.argmin(verts[:, 2])), int(np.argmax(verts[:, 2]))]]

    def inside(g):
        return g.dirichlet(np.ones(len(verts))) @ verts

    return Shape(
        "hull", [part], [mesh], None, ends, float(np.ptp(verts[:, 2])), np.zeros(2), inside
    )


def make_shape(kind: str, rng: np.random.Generator) -> Shape:
    """A random shape of a kind (sizes as the module's docstring says)."""
    size = _loguniform(rng, 0.02, 2.0)
    if kind == "box":
        return box_shape(*_section(rng, size), size)
    if kind == "cylinder":
        return round_shape(*_round(rng, size))
    if kind in ("tube_thick", "tube_thin"):
        r, length = _round(rng, size)
        ratio = rng.uniform(0.3, 0.7) if kind == "tube_thick" else rng.uniform(0.85, 0.97)
        return round_shape(r, length, r * ratio, kind)
    if kind == "L":
        t1, t2 = _section(rng, size)
        return l_shape(t1, t2, size, size * rng.uniform(0.3, 1.0))
    if kind == "box_shell":
        w, h = _section(rng, size)
        return box_shell_shape(w, h, size, rng.uniform(0.05, 0.3) * min(w, h) / 2)
    if kind == "compound":
        r, _ = _round(rng, size)
        r = min(r, size / 2)
        l1 = size * rng.uniform(0.3, 0.7)
        box = (2 * r * rng.uniform(0.5, 2.0), 2 * r * rng.uniform(0.5, 2.0), size - l1)
        return compound_shape(r, l1, box)
    if kind == "hull":
        w, h = _section(rng, size)
        return hull_shape((rng.random((40, 3)) - 0.5) * np.array([w, h, size]) + [0, 0, size / 2])
    raise ValueError(f"unknown shape kind {kind!r}")


# --- links ----------------------------------------------------------------------------------


def _random_rotation(rng: np.random.Generator, aligned: bool) -> np.ndarray:
    if aligned:  # one of the 24 rotations of the cube
        while True:
            m = np.eye(3)[rng.permutation(3)] * rng.choice([-1.0, 1.0], size=3)[:, None]
            if np.linalg.det(m) > 0:
                return m
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _joint(rng, shape: Shape, end: int) -> np.ndarray:
    """A joint near an end of a shape: inset along its axis up to 10 % of its length, off the
    axis up to 40 % of the half-section (a hull's joints are its extreme vertices)."""
    p = shape.ends[end].astype(float).copy()
    if shape.kind == "hull":
        return p
    hx, hy = shape.lateral
    if shape.kind == "L" and end == 1:  # the second arm's end faces along x
        p[0] -= rng.uniform(0.0, 0.1) * shape.length
        p[1] += rng.uniform(-0.4, 0.4) * hy
        p[2] += rng.uniform(-0.4, 0.4) * hx
        return p
    p[2] += (1.0 if end == 0 else -1.0) * rng.uniform(0.0, 0.1) * shape.length
    p[:2] += rng.uniform(-0.4, 0.4, size=2) * shape.lateral
    return p


@dataclass
class Link:
    """A generated link: its exact mass properties in the link frame and what it is drawn from.

    Attributes:
        mass: the link's true mass distribution (link frame).
        rot: the shape's rotation in the link frame.
        span: the joint (origin) and the child joint, shape (2, 3).
        meshes: the geometry in the link frame (the shape's, or its solid envelope).
        size: the shape's length [m] (the scale of a change of the centre of mass).
        tags: what kind of link it is (shape, pose, lumped fraction, geometry).
    """

    mass: Body
    rot: np.ndarray
    span: np.ndarray
    meshes: list
    size: float
    tags: dict


def build_link(
    shape: Shape,
    mass: float,
    rot: np.ndarray,
    joints: tuple[np.ndarray, np.ndarray] | None = None,
    *,
    lumped: float = 0.0,
    lump_at: np.ndarray | None = None,
    envelope: bool = False,
    shrink: float = 1.0,
    tags: dict | None = None,
) -> Link:
    """A correct link of a shape: its uniform structure carrying a point mass of a fraction
    lumped of the mass at lump_at (shape frame), the shape rotated by rot in the link frame
    and placed so that the joint (default: the shape's first end) is the origin.

    Args:
        shape: the shape.
        mass: the link's mass [kg].
        rot: the shape's rotation in the link frame.
        joints: the joint and the child joint in the shape's frame (default: its ends).
        lumped: the point masses' fraction of the mass.
        lump_at: where they are, shape frame, shape (3,) or (k, 3) (the fraction shared
            equally; default: one at the structure's centroid).
        envelope: draw the shape's solid envelope as its geometry (hollow shapes).
        shrink: scale the geometry about the shape's centroid (1: as it is).
        tags: what the link is, for the study's counts.
    """
    j0, j1 = joints if joints is not None else (shape.ends[0], shape.ends[1])
    structure = shape.body(mass * (1.0 - lumped))
    if lumped > 0:
        p = structure.com if lump_at is None else np.asarray(lump_at, dtype=float)
        p = p.reshape(-1, 3)
        share = mass * lumped / len(p)
        local = combine([structure, *(Body(share, q, np.zeros((3, 3))) for q in p)])
    else:
        local = structure
    offset = -rot @ np.asarray(j0, dtype=float)
    tf = np.eye(4)
    tf[:3, :3], tf[:3, 3] = rot, offset
    if shrink != 1.0:
        centre = structure.com
        scale = np.eye(4)
        scale[:3, :3] *= shrink
        scale[:3, 3] = centre * (1.0 - shrink)
        tf = tf @ scale
    meshes = []
    for m in shape.envelope if envelope and shape.envelope else shape.meshes:
        m = m.copy()
        m.apply_transform(tf)
        meshes.append(m)
    span = np.array([np.zeros(3), rot @ (np.asarray(j1, float) - np.asarray(j0, float))])
    return Link(moved(local, rot, offset), rot, span, meshes, float(shape.length), tags or {})


def make_link(rng: np.random.Generator, kind: str | None = None) -> Link:
    """One random correct link (as the module's docstring says)."""
    kind = kind or SHAPES[int(rng.integers(len(SHAPES)))]
    shape = make_shape(kind, rng)
    mass = _loguniform(rng, 1e-3, 1e3)
    frac = 0.0 if rng.random() < 0.3 else float(rng.uniform(0.0, 0.5))
    where, p = "none", None
    if frac > 0:
        where = ("com", "end", "both ends", "inside")[int(rng.integers(4))]
        centroid = shape.body(1.0).com
        if where in ("end", "both ends"):
            ends = [int(rng.integers(2))] if where == "end" else [0, 1]
            p = []
            for e in ends:
                q = shape.ends[e] + 0.1 * (centroid - shape.ends[e])
                if kind not in ("L", "hull"):  # on the axis
                    q = np.array([centroid[0], centroid[1], q[2]])
                p.append(q)
            p = np.array(p)
        elif where == "inside":
            p = shape.inside(rng)
    envelope = shape.envelope is not None and bool(rng.random() < 0.5)
    shrink = float(rng.uniform(0.9, 1.0)) if not envelope and rng.random() < 0.2 else 1.0
    aligned = bool(rng.random() < 0.5)
    rot = _random_rotation(rng, aligned)
    joints = (_joint(rng, shape, 0), _joint(rng, shape, 1))
    tags = {
        "shape": kind,
        "pose": "aligned" if aligned else "random",
        "lumped": frac,
        "lump_at": where,
        "geometry": "envelope" if envelope else "shrunk" if shrink < 1 else "own",
    }
    return build_link(
        shape,
        mass,
        rot,
        joints,
        lumped=frac,
        lump_at=p,
        envelope=envelope,
        shrink=shrink,
        tags=tags,
    )


def planted(link: Link, error: str) -> LinkMass:
    """The link's mass as a file with that error gives it (``'correct'``: none)."""
    b = link.mass
    m, c, i = b.mass, b.com, b.inertia
    if error.startswith("swap_"):
        a, bb = ("xyz".index(error[5]), "xyz".index(error[6]))
        p = np.arange(3)
        p[[a, bb]] = p[[bb, a]]
        i = i[np.ix_(p, p)]
    elif error == "about_joint":
        i = i + parallel_axis(m, c)
    elif error.startswith("mass_"):
        factor = {"x10": 10.0, "x1000": 1e3, "div10": 0.1, "div1000": 1e-3}[error[5:]]
        m = m * factor
    elif error == "inertia_kgmm2":
        i = i * 1e6
    elif error == "inertia_gmm2":
        i = i * 1e9
    elif error == "rot_not_applied":
        i = link.rot.T @ i @ link.rot
    elif error == "rot_twice":
        i = link.rot @ i @ link.rot.T
    elif error == "inertial_not_rotated":
        c, i = link.rot.T @ c, link.rot.T @ i @ link.rot
    elif error != "correct":
        raise ValueError(f"unknown error {error!r}")
    return LinkMass(error, float(m), np.asarray(c, float), np.asarray(i, float))


def relative_change(link: Link, file: LinkMass) -> float:
    """How much a planted error changes the link: inf when it changes the mass, else the
    larger of the tensor's relative change (Frobenius norm) and the centre of mass's move
    over the shape's length."""
    if file.mass_kg != link.mass.mass:
        return math.inf
    d = np.linalg.norm(file.inertia_com - link.mass.inertia)
    move = float(np.linalg.norm(file.com_m - link.mass.com)) / link.size
    return max(float(d / np.linalg.norm(link.mass.inertia)), move)


def judge(file: LinkMass, shape: LinkShape) -> tuple[bool, list[str], dict, str]:
    """(flagged, the criteria that flagged it, the measures, what it was judged against).

    Flagged: realizability fails, or plausibility gives any reason (implausible, or an exact
    bound broken)."""
    real = realizability(file)
    verdict = plausibility(file, shape)
    criteria = [] if real.passed else ["realizability"]
    for text in verdict.reasons:
        criteria += [name for key, name in CRITERIA if key in text]
    flagged = (not real.passed) or bool(verdict.reasons)
    return flagged, criteria, dict(verdict.measures), verdict.against


# --- the study ------------------------------------------------------------------------------


def _row() -> dict:
    return {
        "cases": 0,
        "invisible": 0,
        "judged": 0,
        "flagged": 0,
        "not_judged": 0,
        "criteria": Counter(),
    }


SUBSETS = (
    "uniform, own geometry",
    "lumped mass, own geometry",
    "solid envelope geometry",
    "geometry shrunk by up to 10 %",
)


def study(n: int, seed: int) -> dict:
    """Generate n links, plant every error in each, judge all against geometry and span.

    Args:
        n: links.
        seed: numpy generator seed.

    Returns:
        ``{"n", "seed", "tags": tag → Counter, "rows": kind → context → counts,
        "subsets": subset → context → counts (correct links by mass and geometry),
        "records": kind → list of (change, {context: (flagged, criteria, measures)})}``, kind
        ``'correct'`` or one of :data:`ERRORS`. Counts: ``cases``, ``invisible`` (errors whose
        change is below :data:`INVISIBLE`: not judged), ``judged``, ``flagged``,
        ``not_judged`` (plausibility had nothing to judge against: counted as not flagged)
        and ``criteria`` (Counter: the cases each criterion flagged).
    """
    rng = np.random.default_rng(seed)
    kinds = ("correct", *ERRORS)
    rows = {k: {c: _row() for c in CONTEXTS} for k in kinds}
    subsets = {s: {c: _row() for c in CONTEXTS} for s in SUBSETS}
    records: dict[str, list] = {k: [] for k in kinds}
    tags: dict[str, Counter] = {}
    for _ in range(n):
        link = make_link(rng)
        for key, value in link.tags.items():
            if key == "lumped":
                value = "f = 0" if value == 0 else "f in (0, 0.5]"
            tags.setdefault(key, Counter())[value] += 1
        shapes = {
            "geometry": shape_from_meshes(link.meshes, link.span),
            "span": LinkShape(np.zeros((0, 3)), None, None, link.span),
        }
        if link.tags["geometry"] == "envelope":
            subset = SUBSETS[2]
        elif link.tags["geometry"] == "shrunk":
            subset = SUBSETS[3]
        elif link.tags["lumped"] > 0:
            subset = SUBSETS[1]
        else:
            subset = SUBSETS[0]
        for kind in kinds:
            file = planted(link, kind)
            change = 0.0 if kind == "correct" else relative_change(link, file)
            invisible = kind != "correct" and change < INVISIBLE
            outcome = {}
            targets = [rows[kind]] + ([subsets[subset]] if kind == "correct" else [])
            for ctx in CONTEXTS:
                for target in targets:
                    target[ctx]["cases"] += 1
                    target[ctx]["invisible"] += invisible
                if invisible:
                    continue
                flagged, criteria, measures, against = judge(file, shapes[ctx])
                outcome[ctx] = (flagged, tuple(criteria), measures)
                for target in targets:
                    row = target[ctx]
                    row["judged"] += 1
                    row["flagged"] += flagged
                    row["not_judged"] += against == "nothing"
                    row["criteria"].update(set(criteria))
            records[kind].append((change, outcome))
    return {
        "n": n,
        "seed": seed,
        "tags": tags,
        "rows": rows,
        "subsets": subsets,
        "records": records,
    }


def rate(row: dict, correct: bool) -> float:
    """False-alarm rate (correct links) or miss rate (planted errors) of a row, as a fraction."""
    if not row["judged"]:
        return math.nan
    bad = row["flagged"] if correct else row["judged"] - row["flagged"]
    return bad / row["judged"]


def _cell(row: dict, correct: bool) -> str:
    r = rate(row, correct)
    bad = row["flagged"] if correct else row["judged"] - row["flagged"]
    return f"{100 * r:.3g} % ({bad}/{row['judged']})"


def _quantile(values: list[float], q: float) -> str:
    v = [x for x in values if x is not None and math.isfinite(x)]
    return f"{np.quantile(v, q):.3g}" if v else "–"


def _measure(meas: dict, name: str) -> float | None:
    if name == "com_outside":
        return meas["com_outside_m"] / meas["size_m"] if "size_m" in meas else None
    return meas.get(name)


#: The measures judged, the context they belong to, and how each flags at a threshold.
MEASURES = (
    ("com_outside", "geometry", "HULL_MARGIN", lambda v, t: v > t),
    ("spread_over_half_width", "geometry", "HULL_MARGIN", lambda v, t: v > 1.0 + t),
    ("rho_min", "geometry", "RHO_MIN", lambda v, t: v < t),
    ("rho_max", "geometry", None, None),
    ("spread_ratio", "geometry", "SPREAD_RATIO_MAX", lambda v, t: v > t),
    ("reach", "span", "REACH_MIN", lambda v, t: v < t),
)
#: The values tried for each threshold in the sweep (the module's own among them).
SWEEP = {
    "HULL_MARGIN": (0.0, 0.02, 0.05, 0.1, 0.2),
    "RHO_MIN": (0.3, 0.4, 0.5, 0.6, 0.7),
    "SPREAD_RATIO_MAX": (1.5, 2.0, 2.5, 3.3, 4.0, 6.0),
    "REACH_MIN": (0.3, 0.4, 0.5, 0.6, 0.7),
}


def _reflag(outcome: tuple, ctx: str, thresholds: dict) -> bool:
    """Whether a judged case would be flagged with other thresholds (from its measures)."""
    flagged, criteria, meas = outcome
    if "realizability" in criteria or not meas:
        return flagged
    out = False
    for name, where, constant, test in MEASURES:
        if where != ctx or test is None:
            continue
        v = _measure(meas, name)
        if v is not None and test(v, thresholds[constant]):
            out = True
    return out


def sweep(result: dict) -> list[tuple[str, float, str, int, int, dict]]:
    """Each threshold's values of :data:`SWEEP`, the others at the module's: (threshold,
    value, context, false alarms, correct links, error kind → (misses, visible cases))."""
    import bgcrane.rigid.plausibility as module

    current = {k: getattr(module, k) for k in SWEEP}
    out = []
    for constant, values in SWEEP.items():
        ctx = "span" if constant == "REACH_MIN" else "geometry"
        for value in values:
            th = {**current, constant: value}
            fa = nc = 0
            misses = {}
            for kind, recs in result["records"].items():
                judged = [o[ctx] for _, o in recs if ctx in o]
                flags = [_reflag(o, ctx, th) for o in judged]
                if kind == "correct":
                    fa, nc = sum(flags), len(flags)
                else:
                    misses[kind] = (sum(not f for f in flags), len(flags))
            out.append((constant, value, ctx, fa, nc, misses))
    return out


def report(result: dict) -> str:
    """The study as Markdown tables."""
    tags = result["tags"]
    lines = [
        f"# bgcrane.rigid.plausibility against ground truth: {result['n']} links, seed "
        f"{result['seed']}",
        "",
        "Links per kind: "
        + "; ".join(
            f"{key}: " + ", ".join(f"{k} {v}" for k, v in sorted(c.items()))
            for key, c in tags.items()
            if key != "lump_at"
        )
        + "; lumped mass at: "
        + ", ".join(f"{k} {v}" for k, v in sorted(tags["lump_at"].items())),
        "",
        "Each error is planted in every link; a case that changes the link by less than "
        f"{100 * INVISIBLE:g} % (the tensor, relative, Frobenius norm; the centre of mass, "
        "over the shape's length) describes the same body: invisible, not judged.",
        "Correct: false-alarm rate (flagged / links). Errors: miss rate (not flagged / visible "
        "cases). Flagged: unrealizable, or any reason from plausibility.",
        "",
        "| planted | cases (invisible) | with geometry | span only |",
        "|---|---|---|---|",
    ]
    for kind, row in result["rows"].items():
        g, s = row["geometry"], row["span"]
        what = "correct (false alarms)" if kind == "correct" else f"{kind}: {ERRORS[kind]}"
        lines.append(
            f"| {what} | {g['cases']} ({g['invisible']}) | {_cell(g, kind == 'correct')} | "
            f"{_cell(s, kind == 'correct')} |"
        )
        if kind == "correct":
            for name, sub in result["subsets"].items():
                lines.append(
                    f"| &nbsp;&nbsp;correct: {name} | {sub['geometry']['cases']} | "
                    f"{_cell(sub['geometry'], True)} | {_cell(sub['span'], True)} |"
                )
    lines += [
        "",
        "Criteria that flagged (cases flagged by each; one case may fail several):",
        "",
        "| planted | with geometry | span only |",
        "|---|---|---|",
    ]
    for kind, row in result["rows"].items():
        cells = [
            ", ".join(f"{k} {v}" for k, v in sorted(row[c]["criteria"].items())) or "–"
            for c in CONTEXTS
        ]
        lines.append(f"| {kind} | {cells[0]} | {cells[1]} |")
    lines += [
        "",
        "Measures, min / median / max over the judged cases (flagged when "
        "com_outside/size > HULL_MARGIN, spread_over_half_width > 1 + HULL_MARGIN, rho_min < "
        "RHO_MIN, spread_ratio > SPREAD_RATIO_MAX, reach < REACH_MIN; rho_max is not judged):",
        "",
        "| planted | " + " | ".join(m[0] for m in MEASURES) + " |",
        "|---|" + "---|" * len(MEASURES),
    ]
    for kind, recs in result["records"].items():
        cols = []
        for name, ctx, _, _ in MEASURES:
            vals = [
                _measure(o[ctx][2], name) for _, o in recs if ctx in o and o[ctx][2] is not None
            ]
            vals = [v for v in vals if v is not None]
            cols.append(" / ".join(_quantile(vals, q) for q in (0.0, 0.5, 1.0)))
        lines.append(f"| {kind} | " + " | ".join(cols) + " |")
    lines += [
        "",
        "Miss rate of the errors that keep the mass and scale, by the size of the change:",
        "",
        "| planted | context | 1–10 % | 10–30 % | 30–100 % | >= 100 % |",
        "|---|---|---|---|---|---|",
    ]
    bins = (0.01, 0.1, 0.3, 1.0, math.inf)
    for kind in TENSOR_ERRORS:
        for ctx in CONTEXTS:
            cells = []
            for lo, hi in itertools.pairwise(bins):
                sel = [o[ctx][0] for ch, o in result["records"][kind] if lo <= ch < hi and o]
                missed = sum(not f for f in sel)
                cells.append(
                    f"{100 * missed / len(sel):.0f} % ({missed}/{len(sel)})" if sel else "–"
                )
            lines.append(f"| {kind} | {ctx} | " + " | ".join(cells) + " |")
    rows = sweep(result)
    kinds = list(rows[0][5])
    lines += [
        "",
        "Threshold sweep (one threshold changed, the others at the module's values, "
        "re-judged from the recorded measures): false alarms among the correct links, then "
        "misses of each error kind (counts; visible cases per kind in the header):",
        "",
        "| threshold | context | false alarms | "
        + " | ".join(f"{k} ({rows[0][5][k][1]})" for k in kinds)
        + " |",
        "|---|---|---|" + "---|" * len(kinds),
    ]
    for constant, value, ctx, fa, nc, misses in rows:
        lines.append(
            f"| {constant} = {value:g} | {ctx} | {fa}/{nc} | "
            + " | ".join(str(misses[k][0]) for k in kinds)
            + " |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--links", type=int, default=600, help="links to generate (600)")
    parser.add_argument("--seed", type=int, default=38, help="numpy generator seed (38)")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    result = study(args.links, args.seed)
    print(report(result))
    print(f"\n({args.links} links in {time.perf_counter() - start:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
