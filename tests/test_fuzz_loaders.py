"""Property-based fuzzing of the URDF and MJCF loaders: any text loads or raises our error."""

from __future__ import annotations

import os
import random
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

import bgcrane
from bgcrane.errors import BgcraneError
from bgcrane.io.xmlfile import parse_xml_safely

from .chains import random_chain_urdf
from .fuzzing import edit_text

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

#: Shared settings: reproducible in CI (derandomized, no example database written into the
#: repository), bounded in count, and each example must finish within the deadline.
FUZZ = settings(
    max_examples=150,
    deadline=2000,  # [ms] a load takes 1-10 ms; the bound only catches a hang or a blow-up
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
#: Wall-clock bound of one load [s], checked by the test itself (the deadline above is only
#: enforced by hypothesis when an example is replayed).
LOAD_S = 1.0

#: Fragments that make texts go wrong in the ways the issue lists, and a few more.
NASTY = [
    "nan",
    "NaN",
    "-inf",
    "Infinity",
    "1e400",
    "-1",
    "0",
    "1e300",
    "0 0 0",
    "0x10",
    "1_0",
    "<",
    ">",
    "&",
    '"',
    "'",
    "&lol;",
    "<!DOCTYPE r [<!ENTITY lol 'lol'>]>",
    '<!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]>',
    "<!--",
    "-->",
    "<![CDATA[",
    "</robot>",
    "</link>",
    "</joint>",
    '<link name="a"/>',
    '<link name="base"/>',
    '<joint name="j" type="revolute"><parent link="base"/><child link="a"/></joint>',
    'type="floating"',
    'type="hinge"',
    'type="fixed"',
    'type="prismatic"',
    "<inertial/>",
    '<mass value="-3"/>',
    '<inertia ixx="1" ixy="5" ixz="0" iyy="1" iyz="0" izz="1"/>',
    '<axis xyz="0 0 0"/>',
    '<limit lower="2" upper="1"/>',
    "</mujoco>",
    "<body>",
    "</body>",
    '<include file="x.xml"/>',
    '<joint type="ball"/>',
    "<freejoint/>",
    '<mesh file="/etc/hostname"/>',
    "\x00",
    "\xff",
    "\u0663",
    "é",
]


def _bases() -> dict[str, str]:
    texts = {n: bgcrane.model_path(n).read_text() for n in ("pendulum", "arm", "crane")}
    texts["random"], _ = random_chain_urdf(np.random.default_rng(7), 4)
    return texts


URDF_BASES = _bases()
MJCF_BASES = {n: bgcrane.model_path(n, "mjcf").read_text() for n in ("pendulum", "arm", "crane")}


def _number_text():
    """Numbers as a file might hold them, from ordinary to hostile."""
    return st.one_of(
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
        st.floats(-1e3, 1e3).map(lambda x: f"{x:.6g}"),
        st.sampled_from(["nan", "-nan", "inf", "+Infinity", "1e400", "-0", "0", "1e-320"]),
        st.text(alphabet="0123456789.-+eE xnaif", max_size=8),
    )


@st.composite
def mutated(draw, bases: dict[str, str]) -> bytes:
    """A base text with 1 to 4 edits: cut a span, insert a nasty fragment or random text,
    replace a number, duplicate a span, or truncate; encoded as UTF-8 or, rarely, raw bytes."""
    text = bases[draw(st.sampled_from(sorted(bases)))]
    for _ in range(draw(st.integers(1, 4))):
        n = len(text)
        i = draw(st.integers(0, n))
        kind = draw(st.sampled_from(["cut", "insert", "number", "dup", "truncate", "random"]))
        edited = edit_text(draw, text, kind, i, nasty=NASTY, numbers=_number_text())
        if edited is not None:
            text = edited
        elif kind == "dup":
            j = draw(st.integers(i, min(n, i + 300)))
            text = text[:j] + text[i:j] + text[j:]
        else:
            text = text[:i]
    data = text.encode("utf-8", "surrogatepass")
    if draw(st.integers(0, 19)) == 0:
        data = data.replace(b"\xc3", b"\xff")  # invalid UTF-8
    return data


NAMES = st.sampled_from(["base", "a", "b", "c", "d"])
JOINT_TYPES = st.sampled_from(
    ["revolute", "revolute", "continuous", "prismatic", "fixed", "floating", "planar", "hinge"]
)


def _mostly_ordinary(ordinary, hostile: bool):
    """Ordinary values, or (in a hostile file) hostile number texts one time in four."""
    return st.one_of(ordinary, ordinary, ordinary, _number_text()) if hostile else ordinary


@st.composite
def generated_urdf(draw) -> bytes:
    """A structurally random URDF. Half the examples are ordinary chains (unique names, every
    link with a valid inertial, moving or fixed joints about unit axes), most of which load;
    the other half have links with or without inertials of random values, joints of random
    (also invalid) types between random links, so branches, loops, several roots, dangling
    names and bad numbers all occur."""
    ordinary = draw(st.booleans())
    hostile = not ordinary and draw(st.integers(0, 2)) == 0
    length = _mostly_ordinary(st.floats(-2.0, 2.0).map(lambda x: f"{x:.4g}"), hostile)
    moment = _mostly_ordinary(st.floats(0.01, 1.0).map(lambda x: f"{x:.4g}"), hostile)
    small = _mostly_ordinary(st.just("0"), hostile)
    parts = ['<?xml version="1.0"?><robot name="g">']
    names = draw(st.lists(NAMES, min_size=2 if ordinary else 1, max_size=5, unique=True))
    if not ordinary and draw(st.integers(0, 9)) == 0:
        names.append(draw(NAMES))  # now and then a duplicate name
    for name in names:
        if ordinary or draw(st.integers(0, 3)):
            i = draw(moment)
            izz = i if ordinary else draw(moment)  # ordinary: a realizable inertia
            parts.append(
                f'<link name="{name}"><inertial><origin xyz="{draw(length)} 0 {draw(length)}"/>'
                f'<mass value="{draw(moment)}"/><inertia ixx="{i}" ixy="{draw(small)}" '
                f'ixz="{draw(small)}" iyy="{i}" iyz="{draw(small)}" izz="{izz}"/>'
                "</inertial></link>"
            )
        else:
            parts.append(f'<link name="{name}"/>')
    chain = ordinary or draw(st.booleans())  # names[k] to names[k + 1], or random links
    types = st.sampled_from(["revolute", "continuous", "prismatic"]) if ordinary else JOINT_TYPES
    for k in range(len(names) - 1 if chain else draw(st.integers(0, 5))):
        parent, child = (names[k], names[k + 1]) if chain else (draw(NAMES), draw(NAMES))
        axis = draw(st.sampled_from(["1 0 0", "0 1 0", "0 0 1", "0 0 0"]) | st.just(None))
        if ordinary:
            axis = draw(st.sampled_from(["1 0 0", "0 1 0", "0 0 1"]))
        axis = axis or f"{draw(length)} {draw(length)} {draw(length)}"
        parts.append(
            f'<joint name="j{k}" type="{draw(types)}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{draw(length)} 0 {draw(length)}" '
            f'rpy="0 {draw(length)} 0"/><axis xyz="{axis}"/>'
            f'<limit lower="-{draw(moment)}" upper="{draw(moment)}" effort="1" velocity="1"/>'
            "</joint>"
        )
    parts.append("</robot>")
    return "".join(parts).encode()


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    """A scratch folder, also the working folder (MuJoCo writes MUJOCO_LOG.TXT there on
    errors)."""
    d = tmp_path_factory.mktemp("fuzz")
    bgcrane.load("pendulum")  # pay the one-off imports (yourdfpy ~0.8 s) outside the timing
    old = os.getcwd()
    os.chdir(d)
    yield d
    os.chdir(old)


def _check_urdf(path, data: bytes) -> None:
    """Load the URDF: it must load or raise a BgcraneError, quickly; what loads has a finite,
    symmetric, positive definite mass matrix."""
    path.write_bytes(data)
    start = time.perf_counter()
    try:
        model = bgcrane.load(path)
    except BgcraneError as exc:
        assert str(exc)
        return
    finally:
        assert time.perf_counter() - start < LOAD_S
    m = model.mass_matrix(np.zeros(model.dof))
    assert np.all(np.isfinite(m))
    # M is built from sums of products, so it is symmetric to round-off (seen: 1 ulp), not
    # bitwise; 1e-12 of the largest entry leaves ~1e3 ulps for chains of up to MAX_DOF joints.
    np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-12 * np.abs(m).max())
    assert np.linalg.eigvalsh(m)[0] > 0


@FUZZ
@given(data=mutated(URDF_BASES))
def test_mutated_urdf_loads_or_raises_our_error(workdir, data):
    """Mutated shipped and random-chain URDF texts either load (into a model with a finite,
    positive definite M) or raise a BgcraneError; nothing else, and within LOAD_S."""
    _check_urdf(workdir / "mutated.urdf", data)


@FUZZ
@given(data=generated_urdf())
def test_generated_urdf_loads_or_raises_our_error(workdir, data):
    """Structurally random URDFs (random joint types, links, numbers incl. NaN/Inf) either
    load (with a finite, positive definite M) or raise a BgcraneError."""
    _check_urdf(workdir / "generated.urdf", data)


@FUZZ
@given(data=mutated(MJCF_BASES))
def test_mutated_mjcf_loads_or_raises_our_error(workdir, data):
    """Mutated shipped MJCF texts go through the pre-parse and then MuJoCo (as
    validate.engines.mujoco_backend does): each either compiles, with finite masses and inertias,
    or raises a BgcraneError; nothing else, and within LOAD_S."""
    from validate.engines import mujoco_backend as mb

    path = workdir / "mutated.xml"
    path.write_bytes(data)
    start = time.perf_counter()
    try:
        parse_xml_safely(path, kind="MJCF")
        model = mb.load_model(path)
    except BgcraneError as exc:
        assert str(exc)
        return
    finally:
        assert time.perf_counter() - start < LOAD_S
    assert np.all(np.isfinite(model.body_mass)) and np.all(np.isfinite(model.body_inertia))
    assert np.all(np.isfinite(model.body_pos)) and np.all(np.isfinite(model.jnt_axis))


def test_every_base_text_loads(workdir):
    """The fuzzers' starting points load (so a loader that refused everything would fail
    here, not pass the fuzz tests on refusals alone): each URDF base into a model with a
    positive definite M, each MJCF base through MuJoCo."""
    from validate.engines import mujoco_backend as mb

    for name, text in URDF_BASES.items():
        path = workdir / f"base-{name}.urdf"
        path.write_text(text)
        model = bgcrane.load(path)
        assert np.linalg.eigvalsh(model.mass_matrix(np.zeros(model.dof)))[0] > 0, name
    for name, text in MJCF_BASES.items():
        path = bgcrane.model_path(name, "mjcf")
        assert mb.load_model(path).nbody > 1, name
        assert text == path.read_text()


def test_the_generator_makes_urdfs_that_load(workdir):
    """generated_urdf is not a generator of refusals only: hypothesis finds an example that
    loads (about three in five do: 721 of 1200 with seeds 0 and 1, measured)."""
    from hypothesis import find

    def loads(data: bytes) -> bool:
        path = workdir / "found.urdf"
        path.write_bytes(data)
        try:
            return bgcrane.load(path).dof >= 1
        except BgcraneError:
            return False

    # A fixed seed: the search's outcome must not depend on which worker or run draws it.
    found = find(
        generated_urdf(),
        loads,
        # generation only: any example that loads will do, so none is shrunk
        settings=settings(max_examples=200, database=None, phases=[Phase.generate]),
        random=random.Random(0),
    )
    assert loads(found)
