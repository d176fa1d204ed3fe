"""Whether each link's mass and inertia describe a body that could exist, and one that fits
the shape the file gives it.

An engine cross-check proves that two programs compute the same dynamics from the same
numbers; it cannot see whether the numbers are a machine's. This module judges them on their
own, link by link, in two steps:

1. **Realizability** (:func:`realizability`): the inertia tensor about the centre of mass is
   finite, positive semi-definite, its principal moments meet the triangle inequality
   I1 + I2 >= I3, and a massless link has none. These are the conditions for a non-negative
   mass density to exist with those moments (they say that the second moments of the mass,
   Σ = (tr(I)/2 · 1 − I) / m, are a covariance matrix). A link failing one describes no body.
2. **Plausibility** (:func:`plausibility`): the uniform-density box with the same principal
   moments (the *equivalent box*, extents √12 σ along the principal axes, σ² the eigenvalues
   of Σ) set against what the file says of the link's shape:

   * its geometry (collision and visual primitives and meshes,
     :func:`bgcrane.rigid.urdf_links.urdf_link_shapes`): the
     centre of mass must lie inside the geometry's convex hull and the mass cannot spread
     further than the geometry reaches (Popoviciu's inequality: a distribution on an interval
     of width w has σ <= w / 2). Both bounds are exact for mass inside the hull; their margins
     only allow for the tessellation of the shapes. Beyond them, the spread along each axis is
     set against the geometry's own uniform-density spread: the ratio ρ = σ_file / σ_shape is
     1 for a uniform solid, up to about 1.4 for a thin-walled one, and falls below 1 where the
     mass gathers at the centre; the limits (:data:`RHO_MIN`, :data:`SPREAD_RATIO_MAX`) are
     derived in their comments;
   * its kinematic span where it has no geometry: the segment from its joint to its children's
     joints and to its centre of mass. A link bridging a span of length s must carry mass along
     it: the equivalent box's extent along the span is set against s (:data:`REACH_MIN`).

The two exact bounds against the geometry make a link *impossible* (``Plausibility.impossible``;
``validate`` fails on it); the others make it *implausible* (a finding). Every threshold is a
module constant with its derivation; ``tools/inertia_study.py`` measures the false-alarm and
miss rates on links of known shape with planted errors (the README, "Inertias no body could
have"; ``tests/test_plausibility.py`` plants each kind). SI units throughout:
masses [kg], lengths [m], inertias [kg m^2].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "LinkMass",
    "LinkShape",
    "LinkVerdict",
    "Plausibility",
    "Realizability",
    "check_links",
    "equivalent_box",
    "plausibility",
    "realizability",
    "shape_from_meshes",
]

#: Relative tolerance of the realizability conditions: a tensor's smallest principal moment
#: may be −TOL · its largest, and I1 + I2 may fall short of I3 by TOL · |λ|max. Files print six to
#: eight significant digits; a thin rod or a flat plate written so sits on the boundary and its
#: printed digits move it by up to 5e-7 relative (half a unit in the sixth digit of each
#: entry, three entries per moment): 1e-6 keeps those and still refuses every real violation of
#: the corpus (the smallest, Allegro's link_3.0, is 0.43 relative).
REALIZABILITY_TOL = 1e-6
#: Absolute floor of that tolerance, as a length: a principal moment may be negative by
#: m · FLOOR_M², the inertia of the link's mass a micrometre from its centre. Files that mean a
#: point mass write zeros that their exporter's round-off leaves at ±1e-20 kg m^2 (iCub's
#: ankles); no manufacturing is that accurate, and MuJoCo's own floor (mjMINVAL, 1e-15) is far
#: above it.
FLOOR_M = 1e-6
#: Margin of the two exact bounds against the geometry (centre of mass inside the hull, spread
#: within half the width), as a fraction of the geometry's width: a circle drawn with 32
#: segments lies within 0.5 % of the true one, a shape exported from CAD within its chordal
#: tolerance; 5 % also covers a collision shape drawn a little inside the part.
HULL_MARGIN = 0.05
#: Least spread ρ = σ_file / σ_shape along any axis. A link whose mass is a uniform structure
#: of its shape carrying a lumped part (motor, gearbox) of a fraction f of its mass at its
#: centre of mass has ρ² = 1 − f along every axis; real links carry at most about three
#: quarters of their mass in such parts (a motor inside a thin housing): ρ >= 0.5. A mass a
#: factor k too large (grams written as kilograms: k = 1000) gives ρ = 1/√k.
RHO_MIN = 0.5
#: Largest ratio between the spreads ρ along two axes. A link carrying a fraction f of its
#: mass as two lumped parts (motors) at its two ends, on its axis, has ρ² = 1 + 2f along it
#: and 1 − f across it: √((1 + 2f)/(1 − f)) = √10 = 3.16 at RHO_MIN's f = 3/4. (A thin-walled
#: tube against its solid gives √2 across, within that.) An inertia about the wrong axes
#: exchanges two spreads: a link twice as long as it is wide gives 2 × 2 = 4. The study
#: (tools/inertia_study.py, 3000 correct links with up to half their mass lumped) measured
#: at most 2.49.
SPREAD_RATIO_MAX = 3.3
#: Least reach of a link without geometry: the equivalent box's extent along its span over
#: the span's length. A uniform rod from joint to joint reaches 1; a rod carrying a fraction f
#: of its mass lumped at its middle reaches √(1 − f), 0.5 at f = 3/4 (:data:`RHO_MIN`'s bound).
#: There is no upper bound: a link whose joints coincide (a spherical wrist) spans only the
#: distance to its centre of mass, and real robots' links reach up to 39 (the 90th percentile
#: of example-robot-data's links without geometry), so an inertia too large for its mass
#: (wrong units) is seen only against geometry.
REACH_MIN = 0.5
#: Most vertices kept from one link's meshes for the hull (an even subsample beyond it).
MAX_HULL_POINTS = 20000


@dataclass(frozen=True)
class LinkMass:
    """One link's mass as a file gives it.

    Attributes:
        name: the link (URDF ``<link>``, MJCF ``<body>``).
        mass_kg: mass [kg].
        com_m: centre of mass in the link frame [m], shape (3,).
        inertia_com: inertia about the centre of mass in link axes [kg m^2], shape (3, 3).
        where: the element that gives it (``link 'x' / inertial``), for messages.
    """

    name: str
    mass_kg: float
    com_m: np.ndarray
    inertia_com: np.ndarray
    where: str = ""


@dataclass(frozen=True)
class LinkShape:
    """What a file says of a link's shape, in the link frame [m].

    Attributes:
        points_m: vertices of the link's geometry (primitives tessellated, meshes' vertices),
            shape (n, 3); empty when the file draws none.
        uniform_sigma2: second moments of the geometry filled with a uniform density about its
            own centroid, shape (3, 3) (Σ, m^2), or None without geometry.
        centroid_m: that centroid, shape (3,), or None.
        span_m: the link's joint (the link frame's origin, for a link with a parent joint) and
            its child joints' origins, shape (k, 3).
        source: ``'collision'``, ``'visual'``, ``'collision+visual'`` or ``''``.
        notes: what could not be read (a mesh file missing, a format trimesh cannot load).
    """

    points_m: np.ndarray
    uniform_sigma2: np.ndarray | None
    centroid_m: np.ndarray | None
    span_m: np.ndarray
    source: str = ""
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class Realizability:
    """Whether a link's inertia is that of some body.

    Attributes:
        link: the link.
        mass_kg: its mass [kg].
        moments: principal moments about the centre of mass, ascending [kg m^2], shape (3,).
        axes: their axes as columns, in link axes, shape (3, 3).
        failures: each failed condition in words (empty: realizable).
        violation: the worst violation, relative (−λ1/|λ|max, (λ3 − λ1 − λ2)/|λ|max, 1 for a
            massless link with inertia or a non-finite value; 0 when realizable).
    """

    link: str
    mass_kg: float
    moments: np.ndarray
    axes: np.ndarray
    failures: tuple[str, ...]
    violation: float

    @property
    def passed(self) -> bool:
        """No condition failed."""
        return not self.failures


@dataclass(frozen=True)
class Plausibility:
    """Whether a link's mass distribution fits the shape the file gives the link.

    Attributes:
        link: the link.
        extents_m: the equivalent uniform box's extents along ``axes`` [m], shape (3,).
        axes: the principal axes as columns, in link axes, shape (3, 3).
        against: ``'geometry'``, ``'span'`` or ``'nothing'`` (a link with neither, or without
            mass: not judged).
        measures: the numbers judged (name → value), e.g. ``rho_min``, ``reach``.
        reasons: each criterion failed, with the numbers that make it so (empty: plausible).
        impossible: the reasons that break an exact bound (the centre of mass outside the
            geometry's hull, a spread beyond half its width): no mass inside the geometry has
            this inertia. The others are departures beyond what real links show.
    """

    link: str
    extents_m: np.ndarray
    axes: np.ndarray
    against: str
    measures: dict = field(default_factory=dict)
    reasons: tuple[str, ...] = ()
    impossible: tuple[str, ...] = ()

    @property
    def verdict(self) -> str:
        """``'plausible'``, ``'implausible'``, ``'impossible'`` (an exact bound broken: see
        ``impossible``) or ``'not judged'``."""
        if self.against == "nothing":
            return "not judged"
        if self.impossible:
            return "impossible"
        return "implausible" if self.reasons else "plausible"


@dataclass(frozen=True)
class LinkVerdict:
    """Both judgements of one link, with what they were made from."""

    mass: LinkMass
    shape: LinkShape
    realizability: Realizability
    plausibility: Plausibility


def _principal(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    sym = 0.5 * (inertia + inertia.T)
    moments, axes = np.linalg.eigh(sym)
    return moments, axes


def realizability(link: LinkMass) -> Realizability:
    """Judge whether a link's inertia is that of a body with a non-negative mass density.

    Args:
        link: the link's mass.

    Returns:
        The principal moments and every failed condition.
    """
    inertia = np.asarray(link.inertia_com, dtype=float)
    if not (np.all(np.isfinite(inertia)) and math.isfinite(link.mass_kg)):
        return Realizability(
            link.name, link.mass_kg, np.full(3, np.nan), np.eye(3), ("a value is not finite",), 1.0
        )
    moments, axes = _principal(inertia)
    failures = []
    violation = 0.0
    top = float(np.max(np.abs(moments)))
    tol = REALIZABILITY_TOL * top + max(link.mass_kg, 0.0) * FLOOR_M**2
    l1, l2, l3 = (float(x) for x in moments)
    text = f"principal moments {l1:.6g}, {l2:.6g}, {l3:.6g} kg m^2"
    if link.mass_kg < 0:
        failures.append(f"negative mass {link.mass_kg:g} kg")
        violation = 1.0
    if top > 0 and l1 < -tol:
        failures.append(
            f"not positive semi-definite: {text}; the smallest is negative (check the signs of "
            "ixy, ixz, iyz: tensor entries, −∫xy dm)"
        )
        violation = max(violation, -l1 / top)
    if top > 0 and l1 + l2 < l3 - tol:
        failures.append(
            f"triangle inequality I1 + I2 >= I3 fails: {text} ({l1 + l2:.6g} < {l3:.6g}); "
            "no mass distribution has a moment larger than the sum of the other two"
        )
        violation = max(violation, (l3 - l1 - l2) / top)
    if link.mass_kg == 0 and top > 0:
        failures.append(f"no mass but rotational inertia ({text})")
        violation = max(violation, 1.0)
    return Realizability(link.name, link.mass_kg, moments, axes, tuple(failures), violation)


def _sigma2(mass_kg: float, inertia: np.ndarray) -> np.ndarray:
    """Second moments of the mass about the centre of mass, Σ = (tr I / 2 · 1 − I) / m [m^2]."""
    return (0.5 * np.trace(inertia) * np.eye(3) - inertia) / mass_kg


def equivalent_box(link: LinkMass) -> tuple[np.ndarray, np.ndarray]:
    """The uniform box with a link's mass and principal moments.

    Args:
        link: the link (mass > 0).

    Returns:
        (extents [m], shape (3,): √12 σ along each principal axis, σ² the eigenvalues of Σ,
        negative ones clipped to 0; axes as columns in link axes, shape (3, 3)).
    """
    sig2 = _sigma2(link.mass_kg, np.asarray(link.inertia_com, dtype=float))
    var, axes = np.linalg.eigh(0.5 * (sig2 + sig2.T))
    return np.sqrt(12.0 * np.clip(var, 0.0, None)), axes


def _widths(points: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    proj = points @ dirs
    return proj.max(axis=0) - proj.min(axis=0)


def _com_outside(points: np.ndarray, com: np.ndarray) -> float:
    """How far the centre of mass lies outside the points' convex hull [m] (<= 0: inside)."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(points)
    except (QhullError, ValueError):  # flat or too few points: the bounding box instead
        lo, hi = points.min(axis=0), points.max(axis=0)
        return float(np.max(np.maximum(lo - com, com - hi)))
    return float(np.max(hull.equations[:, :3] @ com + hull.equations[:, 3]))


def plausibility(link: LinkMass, shape: LinkShape) -> Plausibility:
    """Judge whether a realizable link's mass distribution fits its geometry or its span.

    Args:
        link: the link's mass (realizable, mass > 0; otherwise not judged).
        shape: what the file says of its shape.

    Returns:
        The equivalent box, the measures and every criterion failed with its numbers.
    """
    if link.mass_kg <= 0 or not realizability(link).passed:
        return Plausibility(link.name, np.zeros(3), np.eye(3), "nothing")
    extents, axes = equivalent_box(link)
    sig2 = _sigma2(link.mass_kg, np.asarray(link.inertia_com, dtype=float))
    com = np.asarray(link.com_m, dtype=float)
    reasons: list[str] = []
    hard: list[str] = []
    measures: dict[str, float] = {}
    if shape.points_m.shape[0] >= 1:
        pts = shape.points_m
        # Directions: the principal axes of the file's inertia, of the shape's, and the link's.
        dirs = [axes, np.eye(3)]
        if shape.uniform_sigma2 is not None:
            dirs.append(np.linalg.eigh(shape.uniform_sigma2)[1])
        dirs = np.concatenate(dirs, axis=1)
        widths = _widths(pts, dirs)
        size = float(np.max(widths))
        sig = np.sqrt(np.clip(np.einsum("ik,ij,jk->k", dirs, sig2, dirs), 0.0, None))
        outside = _com_outside(pts, com) if pts.shape[0] >= 4 else 0.0
        measures["com_outside_m"] = outside
        measures["size_m"] = size
        if outside > HULL_MARGIN * size:
            hard.append(
                f"centre of mass {_vec(com)} m lies {outside:.3g} m outside the link's "
                f"geometry ({shape.source}, {size:.3g} m across)"
            )
        ok = widths > 0
        popoviciu = np.where(
            ok, 2.0 * sig / np.where(ok, widths, 1.0), np.where(sig > 0, np.inf, 0)
        )
        k = int(np.argmax(popoviciu))
        measures["spread_over_half_width"] = float(popoviciu[k])
        if popoviciu[k] > 1.0 + HULL_MARGIN:
            hard.append(
                f"mass spreads σ = {sig[k]:.3g} m along {_vec(dirs[:, k])}, more than half the "
                f"geometry's width there ({widths[k]:.3g} m / 2): no mass inside the geometry "
                "spreads so far (the inertia too large for the mass: about another point, or "
                "the mass too small)"
            )
        if shape.uniform_sigma2 is not None:
            gsig = np.sqrt(
                np.clip(np.einsum("ik,ij,jk->k", dirs, shape.uniform_sigma2, dirs), 0, None)
            )
            use = gsig > 1e-6 * max(size, 1e-300)
            if np.any(use):
                rho = sig[use] / gsig[use]
                d_use = dirs[:, use]
                lo, hi = int(np.argmin(rho)), int(np.argmax(rho))
                measures["rho_min"] = float(rho[lo])
                measures["rho_max"] = float(rho[hi])
                if rho[lo] < RHO_MIN:
                    reasons.append(
                        f"mass gathered far more than its geometry's: σ = {sig[use][lo]:.3g} m "
                        f"along {_vec(d_use[:, lo])} against {gsig[use][lo]:.3g} m for the "
                        f"geometry filled uniformly (ratio {rho[lo]:.3g} < {RHO_MIN}; the mass "
                        "too large, or the inertia too small)"
                    )
                ratio = float(rho[hi] / rho[lo]) if rho[lo] > 0 else math.inf
                measures["spread_ratio"] = ratio
                if ratio > SPREAD_RATIO_MAX:
                    reasons.append(
                        f"mass spread along other axes than the geometry's: σ/σ_shape is "
                        f"{rho[hi]:.3g} along {_vec(d_use[:, hi])} and {rho[lo]:.3g} along "
                        f"{_vec(d_use[:, lo])} (ratio {ratio:.3g} > {SPREAD_RATIO_MAX}; "
                        "the inertia about other axes than the link's)"
                    )
        against = "geometry"
    else:
        ends = np.vstack([shape.span_m.reshape(-1, 3), com])
        # The span: from the link's joint (the first point, or the centre of mass for a root)
        # to the farthest of its child joints and its centre of mass.
        start = ends[0]
        lengths = np.linalg.norm(ends - start, axis=1)
        far = int(np.argmax(lengths))
        span = float(lengths[far])
        if span <= 1e-9 or ends.shape[0] < 2:
            return Plausibility(link.name, extents, axes, "nothing", {"span_m": span})
        u = (ends[far] - start) / span
        reach = float(np.sum(extents * np.abs(axes.T @ u)) / span)
        measures = {"span_m": span, "reach": reach}
        if reach < REACH_MIN:
            largest = int(np.argmax(extents))
            reasons.append(
                f"mass cannot reach its joints: the equivalent box is {reach * span:.3g} m long "
                f"along the {span:.3g} m span from {_vec(start)} to {_vec(ends[far])} (reach "
                f"{reach:.3g} < {REACH_MIN}); its largest extent, {extents[largest]:.3g} m, lies "
                f"along {_vec(axes[:, largest])}"
            )
        against = "span"
    return Plausibility(
        link.name, extents, axes, against, measures, tuple(hard + reasons), tuple(hard)
    )


def _vec(v) -> str:
    return "(" + ", ".join(f"{x:.3g}" for x in np.asarray(v, dtype=float)) + ")"


def check_links(masses: list[LinkMass], shapes: dict[str, LinkShape]) -> list[LinkVerdict]:
    """Judge every link: realizability, then plausibility against its shape.

    Args:
        masses: the links' masses.
        shapes: link name → its shape (a link missing here has neither geometry nor span).

    Returns:
        One verdict per link, in the order of ``masses``.
    """
    empty = LinkShape(np.zeros((0, 3)), None, None, np.zeros((0, 3)))
    out = []
    for link in masses:
        shape = shapes.get(link.name, empty)
        out.append(LinkVerdict(link, shape, realizability(link), plausibility(link, shape)))
    return out


def _uniform(meshes: list) -> tuple[np.ndarray | None, np.ndarray | None, list[str]]:
    """Σ (m^2) and centroid of the meshes filled with one density (overlaps counted twice);
    a mesh that does not enclose a volume counts as its convex hull."""
    notes = []
    vol, first, second = 0.0, np.zeros(3), np.zeros((3, 3))
    for mesh in meshes:
        m = mesh
        if not (mesh.is_watertight and mesh.volume > 0):
            try:
                m = mesh.convex_hull
            except Exception:
                continue
            notes.append("a mesh that encloses no volume counted as its convex hull")
        v = float(m.volume)
        if not v > 0:
            continue
        c = np.asarray(m.center_mass, dtype=float)
        # trimesh's moment_inertia is about the centre of mass for density 1: Σ_i = (trI/2 − I)/v
        sig_i = _sigma2(v, np.asarray(m.moment_inertia, dtype=float))
        vol += v
        first += v * c
        second += v * (sig_i + np.outer(c, c))
    if vol <= 0:
        return None, None, notes
    centroid = first / vol
    return second / vol - np.outer(centroid, centroid), centroid, sorted(set(notes))


def shape_from_meshes(meshes: list, span_m: np.ndarray, *, source: str = "mesh") -> LinkShape:
    """A link's shape from trimesh meshes already in the link frame (for generated links).

    Args:
        meshes: ``trimesh.Trimesh`` objects in link coordinates [m].
        span_m: the link's joint and child joints, shape (k, 3).
        source: what the meshes are, for messages.
    """
    pts = (
        np.vstack([np.asarray(m.vertices, dtype=float) for m in meshes])
        if meshes
        else np.zeros((0, 3))
    )
    sig2, centroid, notes = _uniform(meshes)
    return LinkShape(
        _thin(pts),
        sig2,
        centroid,
        np.asarray(span_m, dtype=float).reshape(-1, 3),
        source,
        tuple(notes),
    )


def _thin(points: np.ndarray) -> np.ndarray:
    if points.shape[0] <= MAX_HULL_POINTS:
        return points
    step = math.ceil(points.shape[0] / MAX_HULL_POINTS)
    return points[::step]
