"""bgcrane.rigid.plausibility against ground truth (issue 38, part 3): the generator of
tools/inertia_study.py checked against trimesh, realizability on hand-made tensors, each
planted error on a clear case, and the study's false-alarm and miss rates at a small N."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from bgcrane.rigid.plausibility import LinkMass, LinkShape, realizability, shape_from_meshes

_PATH = Path(__file__).resolve().parent.parent / "tools" / "inertia_study.py"
_SPEC = importlib.util.spec_from_file_location("inertia_study", _PATH)
S = importlib.util.module_from_spec(_SPEC)
sys.modules["inertia_study"] = S  # dataclasses look their module up
_SPEC.loader.exec_module(S)

#: The shape's z axis along the link's x (a link drawn along x, as most files do).
Z_TO_X = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])


def _unit(mesh) -> np.ndarray:
    """trimesh's inertia per unit mass about the centre of mass."""
    return np.asarray(mesh.moment_inertia) / mesh.volume


# --- the generator ------------------------------------------------------------------------


def test_box_closed_form_is_trimesh():
    ext = (0.3, 0.7, 1.9)
    np.testing.assert_allclose(
        S.box_inertia(1.0, ext), _unit(trimesh.creation.box(extents=ext)), rtol=1e-12, atol=1e-14
    )


@pytest.mark.parametrize("r_in", [0.0, 0.35, 0.46])
def test_cylinder_and_tube_closed_forms_are_trimesh(r_in):
    # A regular n-gon's second moment per area is r²(2 + cos(2π/n))/12 against the circle's r²/4
    # (polar, halved): 1024 sections differ by 6e-6, the study's 64 by 1.6e-3.
    r, length = 0.5, 1.3
    exact = (
        S.cylinder_inertia(1.0, r, length) if r_in == 0 else S.tube_inertia(1.0, r_in, r, length)
    )
    for sections, rtol in ((1024, 1e-4), (S.SECTIONS, 3e-3)):
        if r_in == 0:
            mesh = trimesh.creation.cylinder(radius=r, height=length, sections=sections)
        else:
            mesh = trimesh.creation.annulus(r_min=r_in, r_max=r, height=length, sections=sections)
        np.testing.assert_allclose(exact, _unit(mesh), rtol=rtol, atol=1e-9)
    assert abs(exact[2, 2] - _unit(mesh)[2, 2]) / exact[2, 2] > 1e-4  # the 64-gon is not exact


@pytest.mark.parametrize(
    "shape",
    [
        S.l_shape(0.05, 0.08, 0.6, 0.4),
        S.box_shell_shape(0.2, 0.1, 0.7, 0.01),
    ],
    ids=["L", "box_shell"],
)
def test_compound_closed_forms_are_trimesh(shape):
    """The parallel-axis combination of the pieces is trimesh's mass properties of the union
    (the pieces do not overlap)."""
    body = shape.body(3.0)
    mesh = trimesh.util.concatenate(shape.meshes)
    np.testing.assert_allclose(body.com, mesh.center_mass, atol=1e-12)
    exact = S.mesh_body(mesh, 3.0)
    np.testing.assert_allclose(body.inertia, exact.inertia, rtol=1e-9, atol=1e-12)


def test_generated_link_frame_matches_its_geometry():
    """A uniform link in the link frame: its centre of mass and Σ are the geometry's own."""
    rng = np.random.default_rng(5)
    for kind in ("box", "L", "box_shell", "hull", "compound"):
        rot = S._random_rotation(rng, aligned=False)
        link = S.build_link(S.make_shape(kind, rng), 7.0, rot)
        shape = shape_from_meshes(link.meshes, link.span)
        np.testing.assert_allclose(link.mass.com, shape.centroid_m, atol=1e-9)
        sig2 = (0.5 * np.trace(link.mass.inertia) * np.eye(3) - link.mass.inertia) / 7.0
        np.testing.assert_allclose(sig2, shape.uniform_sigma2, rtol=1e-6, atol=1e-12)
        np.testing.assert_allclose(link.span[0], 0.0)


# --- realizability on hand-made tensors ---------------------------------------------------


def _real(mass, inertia):
    return realizability(LinkMass("l", mass, np.zeros(3), np.asarray(inertia, dtype=float)))


def test_not_positive_semidefinite_fails():
    # Eigenvalues −0.5, 2, 2.5. A negative moment breaks the triangle inequality too
    # (λ1 + λ2 < λ2 <= λ3): the violation is the larger, (2.5 + 0.5 − 2) / 2.5.
    r = _real(1.0, [[1.0, 1.5, 0.0], [1.5, 1.0, 0.0], [0.0, 0.0, 2.0]])
    assert not r.passed
    assert any("positive semi-definite" in f for f in r.failures)
    assert any("triangle inequality" in f for f in r.failures)
    assert r.violation == pytest.approx(1.0 / 2.5)


def test_triangle_inequality_fails():
    r = _real(1.0, np.diag([1.0, 1.0, 2.5]))
    assert [f for f in r.failures if "triangle inequality" in f]
    assert not any("semi-definite" in f for f in r.failures)
    assert r.violation == pytest.approx(0.5 / 2.5)


def test_massless_link_with_inertia_fails():
    r = _real(0.0, np.eye(3) * 1e-3)
    assert any("no mass" in f for f in r.failures)


def test_thin_plate_on_the_boundary_passes_and_just_beyond_fails():
    # A flat plate (m, sides a, b): I1 + I2 = I3 exactly; written with six digits in a
    # rotated frame, as files print it.
    m, a, b = 1.7, 0.37, 0.91
    plate = m / 12 * np.diag([b * b, a * a, a * a + b * b])
    rot = S._random_rotation(np.random.default_rng(1), aligned=False)
    printed = np.vectorize(lambda x: float(f"{x:.6g}"))(rot @ plate @ rot.T)
    assert _real(m, printed).passed
    beyond = plate.copy()
    beyond[2, 2] *= 1.0 + 1e-4  # 1e-4 relative outside: a hundred times the tolerance
    r = _real(m, beyond)
    assert any("triangle inequality" in f for f in r.failures)


def test_point_mass_passes():
    assert _real(2.0, np.zeros((3, 3))).passed
    assert _real(2.0, np.diag([1e-20, -1e-20, 0.0])).passed  # exporters' round-off of zeros


# --- each planted error on a clear case ---------------------------------------------------


def _box_link(lumped=0.0):
    """A 1 m × 0.1 m × 0.1 m box of 2 kg along the link's x, its joint at the origin."""
    return S.build_link(S.box_shape(0.1, 0.1, 1.0), 2.0, Z_TO_X, lumped=lumped)


def _judge(link, error):
    """(criteria with the geometry, criteria with the span only): each list empty when the
    case is not flagged, else the criteria its reasons name."""
    file = S.planted(link, error)
    out = []
    for shape in (
        shape_from_meshes(link.meshes, link.span),
        LinkShape(np.zeros((0, 3)), None, None, link.span),
    ):
        flagged, criteria, _, against = S.judge(file, shape)
        assert against in ("geometry", "span")
        assert flagged == bool(criteria)  # every reason is one the study names
        out.append(criteria)
    return out


def test_the_clear_box_is_correct():
    link = _box_link()
    np.testing.assert_allclose(link.mass.com, [0.5, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(link.span, [[0, 0, 0], [1, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(
        link.mass.inertia, S.box_inertia(2.0, (1.0, 0.1, 0.1)), rtol=1e-12, atol=1e-15
    )
    assert _judge(link, "correct") == [[], []]


def test_axes_exchanged_flagged_with_geometry_and_span():
    geometry, span = _judge(_box_link(), "swap_xy")
    assert "spread_ratio" in geometry and "popoviciu" in geometry  # σ 0.29 m across 0.1 m
    assert span == ["reach"]


def test_exchanging_two_equal_axes_is_invisible():
    link = _box_link()
    assert S.relative_change(link, S.planted(link, "swap_yz")) < S.INVISIBLE
    assert S.relative_change(link, S.planted(link, "swap_xy")) > 0.9


def test_tensor_about_the_joint_flagged_with_geometry():
    # Σ gains c cᵀ: σ along the box √(1/12 + 1/4) = 0.577 m, 2σ/w = 1.15 > 1 + HULL_MARGIN.
    geometry, _ = _judge(_box_link(), "about_joint")
    assert geometry == ["popoviciu"]


@pytest.mark.parametrize("error", ["mass_x10", "mass_x1000"])
def test_mass_too_large_flagged_with_geometry_and_span(error):
    geometry, span = _judge(_box_link(lumped=0.3), error)
    assert geometry == ["rho_min"]
    assert span == ["reach"]


@pytest.mark.parametrize("error", ["mass_div10", "mass_div1000", "inertia_kgmm2", "inertia_gmm2"])
def test_inertia_too_large_for_the_mass_flagged_with_geometry(error):
    geometry, _ = _judge(_box_link(lumped=0.3), error)
    assert geometry == ["popoviciu"]


@pytest.mark.parametrize("error", ["rot_not_applied", "rot_twice"])
def test_tensor_in_a_rotated_frame_flagged_with_geometry_and_span(error):
    # The shape's z is the link's x: unrotated, or rotated twice (z → −z), the tensor says the
    # box lies along z.
    geometry, span = _judge(_box_link(), error)
    assert "spread_ratio" in geometry and "popoviciu" in geometry
    assert span == ["reach"]


def test_inertial_in_the_shape_frame_puts_the_centre_of_mass_outside():
    geometry, span = _judge(_box_link(), "inertial_not_rotated")
    assert "hull" in geometry  # (0, 0, 0.5) m, 0.45 m off a box 0.1 m thick
    assert span == ["reach"]


@pytest.mark.parametrize(
    ("shape", "lumped", "lump_at"),
    [
        (S.box_shape(0.2, 0.05, 1.0), 0.0, None),
        (S.round_shape(0.05, 0.8), 0.0, None),
        (S.round_shape(0.05, 0.8, 0.045), 0.0, None),
        (S.round_shape(0.05, 0.8, 0.045), 0.5, [0.0, 0.0, 0.72]),  # a motor at the far end
        (S.l_shape(0.05, 0.05, 0.6, 0.4), 0.0, None),
        (S.box_shell_shape(0.3, 0.1, 0.5, 0.005), 0.5, None),  # a thin housing round a motor
    ],
    ids=["box", "cylinder", "tube", "tube_motor", "L", "housing"],
)
def test_correct_uniform_and_lumped_links_are_plausible(shape, lumped, lump_at):
    rot = S._random_rotation(np.random.default_rng(3), aligned=False)
    link = S.build_link(shape, 4.0, rot, lumped=lumped, lump_at=lump_at)
    assert _judge(link, "correct") == [[], []]


# --- the study's rates --------------------------------------------------------------------

#: Rates measured by ``tools/inertia_study.py --links 3000 --seed 38`` (false alarms: correct
#: links flagged; the others: miss rates of the visible cases), with the geometry and with
#: the span only; a rate of 0 of 3000 may be up to 3/3000 (95 % upper limit, rule of three).
#: The first 300 of those links (the test's, the same seed) gave: no false alarm, none of the
#: mass and unit errors missed with the geometry, mass ×10 missed 29/300 with the span only,
#: axes x/y exchanged 106/274, about the joint 75/299, rotation not applied 78/268, the
#: inertial in the shape's axes 42/290 with the geometry.
MEASURED = {
    ("correct", "geometry"): 0 / 3000,
    ("correct", "span"): 0 / 3000,
    ("mass_x10", "geometry"): 0 / 3000,
    ("mass_x1000", "geometry"): 0 / 3000,
    ("mass_x1000", "span"): 0 / 3000,
    ("mass_div10", "geometry"): 1 / 3000,
    ("mass_div1000", "geometry"): 0 / 3000,
    ("inertia_kgmm2", "geometry"): 0 / 3000,
    ("inertia_gmm2", "geometry"): 0 / 3000,
    ("mass_x10", "span"): 305 / 3000,
    ("swap_xy", "geometry"): 980 / 2765,
    ("about_joint", "geometry"): 892 / 2997,
    ("rot_not_applied", "geometry"): 787 / 2693,
    ("inertial_not_rotated", "geometry"): 393 / 2933,
}
N_LINKS = 300


def _bound(p: float, n: int) -> float:
    """Largest count at n cases that still agrees with rate p: n p + 3 √(n p (1 − p)), the
    binomial 3-sigma margin, p at least 3/3000 (a rate measured as 0 of 3000 may be up to
    that). At n = 300 and p <= 1/1000 it allows 1 false alarm or miss (1.9); for the axes
    exchanged with the geometry (p = 0.354, n = 274) 120 misses, for about the joint 112."""
    p = max(p, 3 / 3000)
    return n * p + 3 * math.sqrt(n * p * (1 - p))


@pytest.fixture(scope="module")
def small_study():
    return S.study(N_LINKS, 38)


def test_study_counts_every_case(small_study):
    rows = small_study["rows"]
    assert small_study["n"] == N_LINKS and small_study["seed"] == 38
    assert sum(small_study["tags"]["shape"].values()) == N_LINKS
    for kind, row in rows.items():
        for ctx in S.CONTEXTS:
            assert row[ctx]["cases"] == N_LINKS
            assert row[ctx]["judged"] + row[ctx]["invisible"] == N_LINKS
            assert row[ctx]["not_judged"] == 0  # every link has geometry and a span
        if kind not in S.TENSOR_ERRORS:
            assert row["geometry"]["invisible"] == 0
    # Exchanging or rotating axes leaves some bodies unchanged (square sections, round
    # shapes along a cube axis): counted apart, a few per cent.
    assert 0 < rows["swap_yz"]["geometry"]["invisible"] < 0.2 * N_LINKS


@pytest.mark.parametrize(("kind", "ctx"), sorted(MEASURED))
def test_study_rates(small_study, kind, ctx):
    row = small_study["rows"][kind][ctx]
    bad = row["flagged"] if kind == "correct" else row["judged"] - row["flagged"]
    assert bad <= _bound(MEASURED[(kind, ctx)], row["judged"]), (kind, ctx, bad, row["judged"])
