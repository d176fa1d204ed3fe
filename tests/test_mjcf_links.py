"""The MJCF side of the inertia check: each body's inertia as the file writes it agrees with
MuJoCo's compiled one and with the URDF of the same model, an inertia MuJoCo refuses or changes
is still judged as written, and MuJoCo's own behaviour is held to what the module assumes."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
import trimesh

from bgcrane.rigid.plausibility import check_links, realizability
from bgcrane.rigid.urdf_links import urdf_link_masses
from validate.engines.mjcf_links import mjcf_links

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = {
    "crane": ROOT / "models" / "mjcf" / "crane.xml",
    "pendulum": ROOT / "models" / "mjcf" / "pendulum.xml",
    "panda": ROOT / "tests" / "data" / "menagerie" / "panda.xml",
}
#: The file's tensor against MuJoCo's compiled R diag(I) Rᵀ, relative to the largest entry.
#: Measured: 0 for every diaginertia (crane, pendulum, the Panda's hand and fingers: MuJoCo keeps
#: the three numbers and the identity quaternion), at most 1.9e-15 for the Panda's fullinertia
#: (MuJoCo's eigen-decomposition and our rotation back, a few ulps); 1e-14 leaves a factor 5.
READ_REL_TOL = 1e-14
#: Orientations (quat, axisangle, xyaxes, zaxis, euler) read here against MuJoCo's: both
#: compose a few rotations in double precision; measured at most 4.3e-15 of the largest entry
#: (20 seeds x 6 euler sequences x 30 bodies), 1e-13 leaves a factor 20.
ORIENT_TOL = 1e-13
#: Mesh vertices: MuJoCo stores them as float32 (relative 6e-8); 1e-6 m on parts of 1 m.
MESH_TOL_M = 1e-6
SEED = 20261238


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def _write(tmp_path: Path, body: str, compiler: str = "") -> Path:
    path = tmp_path / "model.xml"
    path.write_text(
        f"<mujoco><compiler {compiler}/><worldbody>{body}</worldbody></mujoco>", encoding="utf-8"
    )
    return path


@pytest.fixture(scope="module", params=sorted(SHIPPED))
def shipped(request):
    return request.param, mjcf_links(SHIPPED[request.param])


def test_shipped_files_read_as_mujoco_compiles_them(shipped):
    """Every body with an <inertial> in the shipped MJCF files: mass [kg], centre of mass [m]
    and body-frame tensor [kg m^2] as read from the XML equal MuJoCo's compiled ones."""
    name, links = shipped
    assert "compiled the file" in links.engine and "equals the file's" in links.engine
    assert links.masses, name
    for link in links.masses:
        mine = links.compiled[link.name]
        assert link.where.endswith("/ inertial"), link.where
        assert link.mass_kg == pytest.approx(mine.mass_kg, rel=READ_REL_TOL, abs=0)
        assert np.max(np.abs(link.com_m - mine.com_m)) <= READ_REL_TOL
        assert _rel(link.inertia_com, mine.inertia_com) <= READ_REL_TOL, link.name
        assert realizability(link).passed, link.name


def test_shipped_bodies():
    """The bodies read are the file's, in file order; a massless body is left out with a note."""
    names = {k: [m.name for m in mjcf_links(p).masses] for k, p in SHIPPED.items()}
    assert names["crane"] == ["pedestal", "column", "boom", "jib", "payload"]
    assert names["pendulum"] == ["rod"]
    assert names["panda"] == [f"link{i}" for i in range(8)] + [
        "hand",
        "left_finger",
        "right_finger",
    ]
    panda = mjcf_links(SHIPPED["panda"])
    assert any("'link8'" in n and "no mass" in n for n in panda.notes)


@pytest.mark.parametrize("name", ["crane", "pendulum"])
def test_shipped_mjcf_agrees_with_its_urdf(name):
    """The MJCF and the URDF of a shipped model give each link the same mass, centre of mass
    and tensor (same names: validate/stages/geometry.py pairs them by name; both files print
    the same decimal numbers, so they agree exactly, measured 0)."""
    mjcf = {m.name: m for m in mjcf_links(SHIPPED[name]).masses}
    urdf = urdf_link_masses(ROOT / "models" / "urdf" / f"{name}.urdf")
    assert urdf
    for link in urdf:
        mine = mjcf[link.name]
        assert mine.mass_kg == link.mass_kg
        np.testing.assert_array_equal(mine.com_m, link.com_m)
        np.testing.assert_array_equal(mine.inertia_com, link.inertia_com)


def test_shipped_crane_shapes_in_the_body_frame():
    """The crane's geoms as MuJoCo places them (fromto resolved) and each body's span: the boom
    box from its hinge to the knuckle, the column cylinder 3 m tall, radius 0.8 m."""
    links = mjcf_links(SHIPPED["crane"])
    boom = links.shapes["boom"]
    np.testing.assert_allclose(boom.points_m.min(axis=0), [0, -0.4, -0.5], atol=1e-12)
    np.testing.assert_allclose(boom.points_m.max(axis=0), [12, 0.4, 0.5], atol=1e-12)
    np.testing.assert_allclose(boom.span_m, [[0, 0, 0], [12, 0, 0]], atol=1e-12)
    column = links.shapes["column"]
    np.testing.assert_allclose(column.points_m[:, 2].min(), 0, atol=1e-12)
    np.testing.assert_allclose(column.points_m[:, 2].max(), 3, atol=1e-12)
    assert np.max(np.hypot(column.points_m[:, 0], column.points_m[:, 1])) == pytest.approx(0.8)
    assert links.shapes["payload"].span_m.shape == (0, 3)  # a free body spans nothing
    verdicts = {v.mass.name: v for v in check_links(links.masses, links.shapes)}
    assert all(v.plausibility.verdict == "plausible" for v in verdicts.values())
    assert {v.plausibility.against for v in verdicts.values()} == {"geometry"}


def _orientation_bodies(rng) -> list[str]:
    out = []
    for k in range(6):
        q = rng.normal(size=4)
        aa = np.concatenate([rng.normal(size=3), [rng.uniform(-3, 3)]])
        xy = rng.normal(size=6)
        z = rng.normal(size=3)
        eu = rng.uniform(-3, 3, size=3)
        for attr, vals in (
            ("quat", q),
            ("axisangle", aa),
            ("xyaxes", xy),
            ("zaxis", z if k else np.array([0.0, 0.0, -1.0])),
            ("euler", eu),
        ):
            text = " ".join(repr(float(v)) for v in vals)
            out.append(
                f'<body name="{attr}{k}"><joint/><inertial pos="0.1 -0.2 0.3" {attr}="{text}" '
                'mass="1.5" diaginertia="0.3 0.5 0.7"/></body>'
            )
    return out


@pytest.mark.parametrize(
    "compiler", ["", 'angle="radian"', 'eulerseq="XYZ"', 'angle="radian" eulerseq="zXy"']
)
def test_orientations_read_as_mujoco_does(tmp_path, compiler):
    """Every orientation attribute of an <inertial> (quat, axisangle, xyaxes, zaxis, euler),
    in degrees (MJCF's default) and radians and with intrinsic and extrinsic eulerseq: the
    tensor read from the XML equals MuJoCo's compiled one."""
    rng = np.random.default_rng(SEED)
    links = mjcf_links(_write(tmp_path, "".join(_orientation_bodies(rng)), compiler))
    assert "equals the file's" in links.engine
    for link in links.masses:
        assert _rel(link.inertia_com, links.compiled[link.name].inertia_com) <= ORIENT_TOL


def test_orientation_units_matter(tmp_path):
    """The same euler text read in degrees and in radians gives different tensors (so the
    comparison above can see a wrong unit)."""
    body = (
        '<body name="b"><joint/><inertial pos="0 0 0" euler="30 0 0" mass="1" '
        'diaginertia="1 2 2.5"/></body>'
    )
    deg = mjcf_links(_write(tmp_path, body)).masses[0].inertia_com
    rad = mjcf_links(_write(tmp_path, body, 'angle="radian"')).masses[0].inertia_com
    assert _rel(deg, rad) > 0.1


def test_non_psd_fullinertia_is_unrealizable_and_mujoco_refuses_it(tmp_path):
    """A fullinertia with a negative eigenvalue (-1, 1, 3): MuJoCo refuses the file (even with
    boundinertia > 0, mujoco 4.2.0), the module says so in ``engine``, and realizability names
    the body; the shapes still come from MuJoCo's geoms."""
    body = (
        '<body name="ok"><joint/><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>'
        '<body name="bad" pos="1 0 0"><joint/><inertial pos="0 0 0" mass="2" '
        'fullinertia="1 1 1 2 0 0"/><geom type="box" size="0.1 0.2 0.3"/></body></body>'
    )
    for compiler in ("", 'boundinertia="0.01"'):
        path = _write(tmp_path, body, compiler)
        with pytest.raises(ValueError, match="positive eigenvalues"):
            mujoco.MjModel.from_xml_path(str(path))
        links = mjcf_links(path)
        assert "refused" in links.engine and "positive eigenvalues" in links.engine
        assert links.compiled == {}
        verdicts = {v.mass.name: v for v in check_links(links.masses, links.shapes)}
        assert verdicts["ok"].realizability.passed
        bad = verdicts["bad"].realizability
        assert not bad.passed and bad.link == "bad"
        assert "not positive semi-definite" in bad.failures[0]
        assert bad.moments[0] == pytest.approx(-1.0)
        np.testing.assert_allclose(
            links.shapes["bad"].points_m.max(axis=0), [0.1, 0.2, 0.3], atol=1e-12
        )
        np.testing.assert_allclose(links.shapes["ok"].span_m, [[0, 0, 0], [1, 0, 0]])
        assert any("refused" in n for n in links.notes)


def test_triangle_violation_balanced_by_mujoco(tmp_path):
    """A diaginertia 1, 1, 3 breaks I1 + I2 >= I3: MuJoCo refuses it; with balanceinertia it
    compiles three equal moments 5/3. The file's tensor is judged unrealizable, the compiled one
    differs and ``engine`` names the body and the setting."""
    body = '<body name="tri"><joint/><inertial pos="0 0 0" mass="2" diaginertia="1 1 3"/></body>'
    with pytest.raises(ValueError, match="A \\+ B >= C"):
        mujoco.MjModel.from_xml_path(str(_write(tmp_path, body)))
    links = mjcf_links(_write(tmp_path, body, 'balanceinertia="true"'))
    (link,) = links.masses
    np.testing.assert_array_equal(link.inertia_com, np.diag([1.0, 1.0, 3.0]))
    verdict = realizability(link)
    assert not verdict.passed and "triangle inequality" in verdict.failures[0]
    np.testing.assert_allclose(links.compiled["tri"].inertia_com, np.eye(3) * 5 / 3, rtol=1e-15)
    assert realizability(links.compiled["tri"]).passed
    assert "differs from the file's" in links.engine
    assert "'tri'" in links.engine and 'balanceinertia="true"' in links.engine


def test_inertia_from_geoms(tmp_path):
    """A body without <inertial> (inertiafromgeom auto, MuJoCo's default): its mass and tensor
    are MuJoCo's from the geom (a 0.2 x 0.4 x 0.6 m box of density 1000, turned 30° about z,
    centred at (0.5, 0, 0): 48 kg, the box's closed form), with the note; the other body keeps
    its file inertia."""
    body = (
        '<body name="given"><joint/><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>'
        '<body name="geom" pos="0 0 1"><joint/>'
        '<geom type="box" size="0.1 0.2 0.3" pos="0.5 0 0" euler="0 0 30"/></body></body>'
    )
    links = mjcf_links(_write(tmp_path, body))
    by = {m.name: m for m in links.masses}
    assert by["given"].where.endswith("/ inertial")
    geom = by["geom"]
    assert geom.where.endswith("geoms (MuJoCo)")
    mass = 1000 * 0.2 * 0.4 * 0.6
    assert geom.mass_kg == pytest.approx(mass, rel=1e-12)
    np.testing.assert_allclose(geom.com_m, [0.5, 0, 0], atol=1e-12)
    a, b, c = 0.2, 0.4, 0.6
    local = mass / 12 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
    t = math.radians(30)
    rot = np.array([[math.cos(t), -math.sin(t), 0], [math.sin(t), math.cos(t), 0], [0, 0, 1]])
    assert _rel(geom.inertia_com, rot @ local @ rot.T) <= 1e-12
    assert any(
        "'geom'" in n and "computed the mass and inertia from the geoms" in n for n in links.notes
    )
    assert "computed from the geoms for 'geom'" in links.engine


def test_inertiafromgeom_true_overrides_the_file(tmp_path):
    """Under inertiafromgeom="true" MuJoCo ignores the <inertial>: the body is judged on the
    geoms' inertia, and the note says the file's is overridden."""
    body = (
        '<body name="b"><joint/><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>'
        '<geom type="sphere" size="0.1"/></body>'
    )
    links = mjcf_links(_write(tmp_path, body, 'inertiafromgeom="true"'))
    (link,) = links.masses
    assert link.mass_kg == pytest.approx(1000 * 4 / 3 * math.pi * 0.1**3, rel=1e-12)
    assert any("overridden" in n for n in links.notes)


def test_mesh_geom_in_the_body_frame(tmp_path):
    """A mesh geom (an STL box off its own origin, scaled): the shape is MuJoCo's compiled
    vertices placed by geom_pos/geom_quat, i.e. the file's box scaled and moved by the geom's
    pos (float32 vertices: MESH_TOL_M)."""
    box = trimesh.creation.box(extents=[0.2, 0.4, 0.6])
    box.apply_translation([1.0, 2.0, 3.0])
    box.export(tmp_path / "box.stl")
    path = tmp_path / "model.xml"
    path.write_text(
        '<mujoco><asset><mesh name="bx" file="box.stl" scale="1 1 2"/></asset><worldbody>'
        '<body name="m"><joint/><geom type="mesh" mesh="bx" pos="0.1 0 0" euler="0 0 90"/>'
        "</body></worldbody></mujoco>",
        encoding="utf-8",
    )
    links = mjcf_links(path)
    pts = links.shapes["m"].points_m
    # scaled: x 0.9..1.1, y 1.8..2.2, z 5.4..6.6; turned 90° about z: (x, y) -> (-y, x); moved.
    np.testing.assert_allclose(pts.min(axis=0), [0.1 - 2.2, 0.9, 5.4], atol=MESH_TOL_M)
    np.testing.assert_allclose(pts.max(axis=0), [0.1 - 1.8, 1.1, 6.6], atol=MESH_TOL_M)
    (link,) = links.masses
    np.testing.assert_allclose(link.com_m, links.shapes["m"].centroid_m, atol=MESH_TOL_M)


def test_alignfree_compared_in_the_file_frame(tmp_path):
    """With alignfree MuJoCo moves a free body's frame onto its inertial frame; the compiled
    inertia and the geoms are given in the file's frame all the same, with a note."""
    body = (
        '<body name="f" pos="1 2 3"><freejoint/><inertial pos="0.5 0 0" euler="0 0 90" '
        'mass="2" diaginertia="1 2 2.5"/><geom type="box" size="1 1 1"/></body>'
    )
    path = _write(tmp_path, body, 'alignfree="true"')
    assert np.allclose(mujoco.MjModel.from_xml_path(str(path)).body_ipos[1], 0)
    links = mjcf_links(path)
    assert "equals the file's" in links.engine
    np.testing.assert_allclose(links.compiled["f"].com_m, [0.5, 0, 0], atol=1e-12)
    np.testing.assert_allclose(links.shapes["f"].points_m.max(axis=0), [1, 1, 1], atol=1e-12)
    assert any("alignfree" in n for n in links.notes)


def test_span_runs_between_joint_anchors(tmp_path):
    """A body's span: its own joint's anchor (joint pos, in its frame) and each child's joint
    anchor in its frame (the child's pos plus its rotated joint pos); a welded child counts
    at its origin."""
    body = (
        '<body name="a"><joint pos="0.2 0 0"/><inertial pos="0.5 0 0" mass="1" '
        'diaginertia="0.01 0.1 0.1"/>'
        '<body name="b" pos="1 0 0" euler="0 0 90"><joint pos="0.3 0 0"/>'
        '<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body>'
        '<body name="c" pos="0 0 2"><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body>'
        "</body>"
    )
    links = mjcf_links(_write(tmp_path, body))
    np.testing.assert_allclose(
        links.shapes["a"].span_m, [[0.2, 0, 0], [1, 0.3, 0], [0, 0, 2]], atol=1e-12
    )
    np.testing.assert_allclose(links.shapes["b"].span_m, [[0.3, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(links.shapes["c"].span_m, [[0, 0, 0]], atol=1e-12)


@pytest.mark.parametrize(
    ("inertial", "message"),
    [
        # A + B >= C broken by one ulp: MuJoCo refuses, realizability's printed-digit
        # tolerance (1e-6) accepts it.
        ('pos="0 0 0" mass="1" diaginertia="1 1 2.0000000000000004"', "A \\+ B >= C"),
        # a moving body without mass
        ('pos="0 0 0" mass="0" diaginertia="1 1 1"', "mjMINVAL"),
        # an orientation beside fullinertia: a schema error
        ('pos="0 0 0" quat="1 0 0 0" mass="1" fullinertia="1 1 1 0 0 0"', "at most one of"),
    ],
)
def test_what_mujoco_refuses(tmp_path, inertial, message):
    """The installed MuJoCo's rules the module docstring states: each of these files is refused
    with that message, ``engine`` carries it, and the file's inertia is still returned."""
    path = _write(tmp_path, f'<body name="b"><joint/><inertial {inertial}/></body>')
    with pytest.raises(ValueError, match=message):
        mujoco.MjModel.from_xml_path(str(path))
    links = mjcf_links(path)
    assert "refused" in links.engine
    assert [m.name for m in links.masses] == ["b"]
    if "2.0000000000000004" in inertial:
        assert realizability(links.masses[0]).passed
