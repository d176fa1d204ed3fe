"""Bad model files (issue 7): each gets a specific BgcraneError naming the file, the element and
the value, quickly, without reading other files and without unbounded memory."""

from __future__ import annotations

import errno
import os
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import bgcrane
from bgcrane import errors
from bgcrane.errors import BgcraneError, ModelFileError, ModelStructureError
from bgcrane.io.urdf import load_chain
from bgcrane.io.urdf_checks import MAX_DOF, MAX_LINKS
from bgcrane.io.xmlfile import parse_xml_safely

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

#: Wall-clock bound for refusing one bad file [s]. The issue asks for "well under a second";
#: a refusal takes 0.1-5 ms here (the slow yourdfpy import is paid once in the warm-up
#: fixture), so 0.5 s only trips on a hang, a blow-up or an accidental quadratic walk.
REFUSE_S = 0.5
#: Largest growth of the process's peak resident memory allowed while refusing an entity bomb
#: [bytes]: an expanded bomb would need gigabytes, the refusal needs a few kB.
BOMB_RSS_BYTES = 64 * 1024 * 1024

INERTIA = '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>'


def link(name, mass="1", inertia=INERTIA, origin=""):
    """A link with an inertial block."""
    return (
        f'<link name="{name}"><inertial>{origin}<mass value="{mass}"/>{inertia}</inertial></link>'
    )


def joint(name, parent, child, jtype="revolute", *, xyz="0 0 0.5", axis="0 1 0", extra=""):
    """A joint with origin, axis and limits."""
    return (
        f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="{axis}"/>'
        f'<limit lower="-1" upper="1" effort="1" velocity="1"/>{extra}</joint>'
    )


def robot(body, head='<?xml version="1.0"?>'):
    """A URDF robot with a massless base link and the given body."""
    return f'{head}<robot name="r"><link name="base"/>{body}</robot>'


GOOD = robot(link("a") + joint("j1", "base", "a"))


@pytest.fixture(scope="module", autouse=True)
def warm_up(tmp_path_factory):
    """Load one good file so the one-off imports (lxml, yourdfpy: ~0.8 s) are not timed."""
    p = tmp_path_factory.mktemp("warm") / "good.urdf"
    p.write_text(GOOD)
    bgcrane.load(p)


def write(tmp_path, text, name="bad.urdf") -> Path:
    """Write text (str or bytes) to a file in tmp_path."""
    p = tmp_path / name
    p.write_bytes(text if isinstance(text, bytes) else text.encode())
    return p


def refused(path, cls=ModelFileError, *fragments, loader=bgcrane.load):
    """Load path; check it raises cls quickly with the file name and every fragment in the
    message; return the error."""
    start = time.perf_counter()
    with pytest.raises(cls) as info:
        loader(path)
    elapsed = time.perf_counter() - start
    message = str(info.value)
    assert elapsed < REFUSE_S, f"took {elapsed:.3f} s: {message}"
    assert Path(path).name in message
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"
    assert "\n" not in message  # the CLI prints it on one line
    return info.value


def test_every_error_is_a_bgcrane_error():
    """The hierarchy has one root: every exported error class derives from BgcraneError."""
    for name in errors.__all__:
        assert issubclass(getattr(errors, name), BgcraneError), name
    assert issubclass(ModelStructureError, ModelFileError)


# ------------------------------------------------------------------ not XML, truncated, missing
@pytest.mark.parametrize(
    "text",
    ["plain text, no markup", b"\x00\x01\xfe\xff\x89PNG", "", "   \n", "<robot name='r'>"],
    ids=["text", "binary", "empty", "blank", "unclosed"],
)
def test_not_xml(tmp_path, text):
    """Text that is not XML is refused as such, with the line of the fault."""
    refused(write(tmp_path, text), ModelFileError, "not well-formed XML", "line ")


def test_truncated_xml_at_every_tenth_of_each_shipped_model(tmp_path):
    """A shipped URDF cut at any tenth of its length is refused as not well-formed (it may be
    truncated), never loaded as a shorter robot."""
    for name in ("pendulum", "arm", "crane"):
        data = bgcrane.model_path(name).read_bytes()
        for k in range(1, 10):
            p = write(tmp_path, data[: len(data) * k // 10], f"{name}_{k}.urdf")
            refused(p, ModelFileError, "not well-formed XML", "truncated")


def test_wrong_root_element(tmp_path):
    """An MJCF (or any other XML) given as URDF is refused by its root element."""
    p = write(tmp_path, bgcrane.model_path("arm", "mjcf").read_bytes(), "arm.urdf")
    refused(p, ModelFileError, "<mujoco>", "must be <robot>")


def test_missing_file(tmp_path):
    """A path that does not exist: 'not found', with the path."""
    refused(tmp_path / "nowhere.urdf", ModelFileError, "not found")


def test_directory_and_device_are_not_read(tmp_path):
    """A directory or a device (which could be read without end) is refused unread."""
    refused(tmp_path, ModelFileError, "not a regular file", loader=load_chain)
    if Path("/dev/zero").exists():
        with pytest.raises(ModelFileError, match="not a regular file"):
            load_chain("/dev/zero")


def test_unreadable_file(tmp_path, monkeypatch):
    """A file that cannot be opened (permission denied) says so and what to check. Opening is
    made to fail by patching Path.open, since the suite may run as root, which reads any
    file."""
    p = write(tmp_path, GOOD, "locked.urdf")
    real_open = Path.open

    def deny(self, *args, **kwargs):
        if self == p:
            raise PermissionError(errno.EACCES, "Permission denied", str(self))
        return real_open(self, *args, **kwargs)

    monkeypatch.setattr(Path, "open", deny)
    refused(p, ModelFileError, "Permission denied", "permissions")


def test_oversized_file_is_not_read(tmp_path):
    """A file above the size cap is refused from its size, before any parsing."""
    from bgcrane.io.xmlfile import MAX_FILE_BYTES

    p = tmp_path / "huge.urdf"
    with p.open("wb") as f:  # a sparse file: no disk use
        f.truncate(MAX_FILE_BYTES + 1)
    refused(p, ModelFileError, "larger than")


# ------------------------------------------------------------------ entities
def _bomb(levels=10, width=10):
    """A 'billion laughs' document: width**levels copies of 'lol' if expanded (1e10 here)."""
    ents = ['<!ENTITY lol0 "lol">']
    ents += [f'<!ENTITY lol{i} "{f"&lol{i - 1};" * width}">' for i in range(1, levels + 1)]
    return (
        '<?xml version="1.0"?><!DOCTYPE robot [' + "".join(ents) + "]>"
        f'<robot name="&lol{levels};"><link name="base"/>'
        + link("a")
        + joint("j1", "base", "a")
        + "</robot>"
    )


def test_entity_bomb(tmp_path):
    """A billion-laughs file is refused for its DOCTYPE, fast and without the gigabytes that
    expanding it would take (peak RSS growth bounded)."""
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    refused(write(tmp_path, _bomb()), ModelFileError, "DOCTYPE", "<!DOCTYPE>")
    after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    assert after - before < BOMB_RSS_BYTES


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs named pipes (POSIX)")
@pytest.mark.parametrize("form", ["general", "parameter", "external_dtd"])
def test_external_entity_reads_nothing(tmp_path, form):
    """An external entity (XXE) or external DTD pointing at a local file is refused without
    opening that file. The target is a named pipe with no writer: opening it blocks (checked
    with lxml's resolving parser), so a load that returns at all has not touched it. The load
    runs in a subprocess with a timeout, as a blocked open() cannot be interrupted. A second
    entity names a real file holding a secret, which must not show up in the message."""
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET-CONTENT")
    uri = fifo.as_uri()
    heads = {
        "general": f'<!DOCTYPE robot [<!ENTITY x SYSTEM "{uri}"><!ENTITY s SYSTEM '
        f'"{secret.as_uri()}">]><robot name="r"><link name="base">&x;&s;</link>',
        "parameter": f'<!DOCTYPE robot [<!ENTITY % x SYSTEM "{uri}"> %x;]><robot name="r">'
        '<link name="base"/>',
        "external_dtd": f'<!DOCTYPE robot SYSTEM "{uri}"><robot name="r"><link name="base"/>',
    }
    body = link("a") + joint("j1", "base", "a")
    p = write(tmp_path, f'<?xml version="1.0"?>{heads[form]}{body}</robot>')
    code = (
        "import sys, bgcrane\n"
        "try:\n    bgcrane.load(sys.argv[1])\n"
        "except bgcrane.ModelFileError as e:\n    print(e)\n    sys.exit(3)\n"
    )
    try:
        run = subprocess.run(
            [sys.executable, "-c", code, str(p)],
            capture_output=True,
            text=True,
            timeout=20,  # a refusal takes ~0.2 s including the interpreter's start
            cwd=Path(bgcrane.__file__).parents[1],
        )
    except subprocess.TimeoutExpired:
        pytest.fail("the loader opened the external entity's file (it blocked on the pipe)")
    assert run.returncode == 3, run.stderr
    assert "DOCTYPE" in run.stdout
    assert "TOP-SECRET" not in run.stdout + run.stderr


def test_xinclude_is_not_followed(tmp_path):
    """An XInclude element is an unknown element to URDF: the file it names is not read into
    the model (the robot loads, and nothing of the file appears in it)."""
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET-CONTENT")
    inc = f'<xi:include xmlns:xi="http://www.w3.org/2001/XInclude" href="{secret}" parse="text"/>'
    p = write(tmp_path, GOOD.replace('<link name="base"/>', f'<link name="base"/>{inc}'))
    m = bgcrane.load(p)
    assert "TOP-SECRET" not in repr(m.chain)


# ------------------------------------------------------------------ mass and inertia
@pytest.mark.parametrize(
    "body",
    [
        '<link name="a"/>' + joint("j1", "base", "a"),
        '<link name="a"/>' + joint("j1", "base", "a", "prismatic"),
        link("a", "0", INERTIA.replace("0.1", "0")) + joint("j1", "base", "a"),
        # a point mass on the joint axis: mass, but no inertia about the axis
        link("a", "2", INERTIA.replace("0.1", "0")) + joint("j1", "base", "a"),
        link("a") + joint("j1", "base", "a") + '<link name="b"/>' + joint("j2", "a", "b"),
    ],
    ids=["no_inertial", "no_inertial_prismatic", "zero_mass", "point_mass_on_axis", "tip"],
)
def test_singular_mass_matrix(tmp_path, body):
    """A moving joint that moves nothing with mass or inertia leaves M singular: refused at
    load, naming the joint and saying to add an <inertial>."""
    e = refused(write(tmp_path, robot(body)), ModelStructureError, "singular", "<inertial>")
    assert e.element in ("joint 'j1'", "joint 'j2'")
    assert ("j2" in str(e)) == ("j2" in body)


def test_massless_frame_without_inertial_is_fine(tmp_path):
    """A link without <inertial> is a massless frame (as in Pinocchio) when something with
    mass moves after it: the chain loads with its mass taken from the link after it."""
    body = (
        '<link name="a"/>'
        + joint("j1", "base", "a")
        + link("b", "3")
        + joint("j2", "a", "b", axis="1 0 0")
    )
    m = bgcrane.load(write(tmp_path, robot(body)))
    assert [b.mass_kg for b in m.chain.bodies] == [0.0, 3.0]
    assert np.all(np.linalg.eigvalsh(m.mass_matrix(np.zeros(2))) > 0)


def test_negative_mass(tmp_path):
    """A negative mass is refused, naming the link and the value."""
    p = write(tmp_path, robot(link("arm", "-2.5") + joint("j1", "base", "arm")))
    e = refused(p, ModelFileError, "link 'arm' / inertial / mass", "negative", "-2.5")
    assert e.value == -2.5


@pytest.mark.parametrize(
    ("inertia", "fragment"),
    [
        ('ixx="-0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"', "positive semi-definite"),
        ('ixx="0.1" ixy="0.5" ixz="0" iyy="0.1" iyz="0" izz="0.1"', "positive semi-definite"),
        ('ixx="0.5" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"', "triangle inequality"),
        ('ixx="1" ixy="0.1" ixz="0" iyy="1" iyz="0" izz="2.5"', "triangle inequality"),
    ],
    ids=["negative_moment", "off_diagonal", "triangle", "triangle_rotated"],
)
def test_impossible_inertia(tmp_path, inertia, fragment, capsys):
    """An inertia tensor with a negative principal moment, or whose principal moments break
    I1 + I2 >= I3, belongs to no rigid body. The file loads as written (Pinocchio loads it
    too, and the engines' checks still run on it); the inertia check names the link, its
    principal moments and the condition, and `validate` exits 1 (issue 38), not 2."""
    from bgcrane.rigid.urdf_links import check_urdf

    p = write(tmp_path, robot(link("a", "1", f"<inertia {inertia}/>") + joint("j1", "base", "a")))
    model = bgcrane.load(p)
    assert model.chain.bodies[0].name == "a"
    (verdict,) = [v for v in check_urdf(p) if v.mass.name == "a"]
    assert not verdict.realizability.passed
    assert any(fragment in f for f in verdict.realizability.failures)
    assert "principal moments" in verdict.realizability.failures[0]
    from validate.cli import main

    code = main(["--urdf", str(p), "--stages", "inertia", "--no-report", "--quiet"])
    out = capsys.readouterr()
    assert code == 1, out.out + out.err
    assert "link 'a' realizable" in out.out and "FAIL" in out.out
    assert "Traceback" not in out.err


def test_zero_mass_with_inertia(tmp_path):
    """Zero mass with non-zero rotational inertia describes no body: loaded, and reported
    by the inertia check naming the link."""
    from bgcrane.rigid.urdf_links import check_urdf

    body = link("a") + joint("j1", "base", "a") + link("b", "0") + joint("j2", "a", "b", "fixed")
    p = write(tmp_path, robot(body))
    bgcrane.load(p)
    (verdict,) = [v for v in check_urdf(p) if v.mass.name == "b"]
    assert verdict.realizability.failures == (
        "no mass but rotational inertia (principal moments 0.1, 0.1, 0.1 kg m^2)",
    )


# ------------------------------------------------------------------ numbers
NON_FINITE = {
    "mass": (link("a", "nan") + joint("j1", "base", "a"), "link 'a' / inertial / mass / value"),
    "ixx": (
        link("a", inertia=INERTIA.replace('ixx="0.1"', 'ixx="inf"')) + joint("j1", "base", "a"),
        "link 'a' / inertial / inertia / ixx",
    ),
    "com": (
        link("a", origin='<origin xyz="0 -Infinity 0"/>') + joint("j1", "base", "a"),
        "link 'a' / inertial / origin / xyz",
    ),
    "joint_xyz": (link("a") + joint("j1", "base", "a", xyz="0 0 NaN"), "joint 'j1' / origin"),
    "axis": (link("a") + joint("j1", "base", "a", axis="0 nan 1"), "joint 'j1' / axis / xyz"),
    "overflow": (link("a", "1e400") + joint("j1", "base", "a"), "link 'a' / inertial / mass"),
    "limit": (
        link("a") + joint("j1", "base", "a").replace('upper="1"', 'upper="+inf"'),
        "joint 'j1' / limit / upper",
    ),
    "dynamics": (
        link("a") + joint("j1", "base", "a", extra='<dynamics damping="nan" friction="0"/>'),
        "joint 'j1' / dynamics / damping",
    ),
    "mimic": (
        link("a")
        + joint("j1", "base", "a")
        + link("b")
        + joint("j2", "a", "b", extra='<mimic joint="j1" multiplier="-inf"/>'),
        "joint 'j2' / mimic / multiplier",
    ),
    "visual": (
        link("a").replace(
            "</link>", '<visual><geometry><box size="1 nan 1"/></geometry></visual></link>'
        )
        + joint("j1", "base", "a"),
        "link 'a' / visual / geometry / box / size",
    ),
    "collision_origin": (
        link("a").replace(
            "</link>",
            '<collision><origin xyz="0 0 0" rpy="inf 0 0"/><geometry><sphere radius="1"/>'
            "</geometry></collision></link>",
        )
        + joint("j1", "base", "a"),
        "link 'a' / collision / origin / rpy",
    ),
    "colour": (
        '<material name="red"><color rgba="1 0 0 nan"/></material>'
        + link("a")
        + joint("j1", "base", "a"),
        "material 'red' / color / rgba",
    ),
}


@pytest.mark.parametrize("case", sorted(NON_FINITE))
def test_nan_or_inf_anywhere(tmp_path, case):
    """NaN or Inf (or a number that overflows to Inf) in any number of a link, joint or
    material, used by the dynamics or not, is refused, naming the element and the value."""
    body, element = NON_FINITE[case]
    e = refused(write(tmp_path, robot(body)), ModelFileError, element, "finite")
    assert e.value is not None


@pytest.mark.parametrize("value", ["heavy", "0x1p3", "1_000", "1,5", "\u0663", "1 2"], ids=repr)
def test_malformed_numbers(tmp_path, value):
    """Words, hex floats, digit separators, decimal commas and non-ASCII digits (which
    Python's float() would partly accept) and a wrong count are refused with the value."""
    p = write(tmp_path, robot(link("a", value) + joint("j1", "base", "a")))
    refused(p, ModelFileError, "link 'a' / inertial / mass / value", "expected 1 number")


def test_absurd_magnitude(tmp_path):
    """A finite number so large that the dynamics would overflow (1e300 kg) is refused with a
    hint about units, rather than failing later as a singular or NaN mass matrix."""
    p = write(tmp_path, robot(link("a", "1e300") + joint("j1", "base", "a")))
    refused(p, ModelFileError, "link 'a' / inertial / mass", "units", "1e300")


# ------------------------------------------------------------------ joints
@pytest.mark.parametrize("jtype", ["hinge", "Revolute", "", "ball"])
def test_unknown_joint_type(tmp_path, jtype):
    """A joint type that URDF does not define is refused, naming the joint, the value and the
    accepted types."""
    p = write(tmp_path, robot(link("a") + joint("j1", "base", "a", jtype)))
    refused(p, ModelFileError, "joint 'j1'", "unknown joint type", "revolute, continuous")


def test_missing_joint_type(tmp_path):
    """A joint without a type attribute is refused like an unknown type."""
    p = write(tmp_path, robot(link("a") + joint("j1", "base", "a").replace(' type="revolute"', "")))
    refused(p, ModelFileError, "joint 'j1'", "unknown joint type")


@pytest.mark.parametrize("axis", ["0 0 0", "1e-20 0 0", "-0 0 0"])
@pytest.mark.parametrize("jtype", ["revolute", "continuous", "prismatic"])
def test_zero_length_axis(tmp_path, jtype, axis):
    """A moving joint whose axis has (numerically) zero length is refused with the value."""
    p = write(tmp_path, robot(link("a") + joint("j1", "base", "a", jtype, axis=axis)))
    refused(p, ModelFileError, "joint 'j1' / axis", "zero length", repr(axis))


def test_limits_inverted_or_negative(tmp_path):
    """A lower limit above the upper one, or a negative effort or velocity limit, is refused."""
    j = joint("j1", "base", "a").replace('lower="-1"', 'lower="2"')
    refused(write(tmp_path, robot(link("a") + j)), ModelFileError, "lower limit", "lower=2")
    j = joint("j1", "base", "a").replace('effort="1"', 'effort="-5"')
    refused(write(tmp_path, robot(link("a") + j)), ModelFileError, "limit / effort", "-5")


# ------------------------------------------------------------------ structure
STRUCTURES = {
    "mimic_of_nothing": (
        link("a")
        + link("b")
        + joint("j1", "base", "a")
        + joint("j2", "a", "b", extra='<mimic joint="ghost" multiplier="1"/>'),
        ["joint 'j2' / mimic", "ghost"],
    ),
    "two_parents": (
        link("a")
        + link("b")
        + joint("j1", "base", "a")
        + joint("j2", "a", "b")
        + joint("j3", "b", "a"),
        ["joint 'j3'", "child of two joints", "loop"],
    ),
    "loop_through_root": (
        link("a") + joint("j1", "base", "a") + joint("j2", "a", "base"),
        ["loop", "'base'", "'a'", "j1", "j2"],
    ),
    "detached_loop": (
        link("a")
        + link("b")
        + link("c")
        + joint("j1", "base", "a")
        + joint("j2", "b", "c")
        + joint("j3", "c", "b"),
        ["loop", "'b'", "'c'", "j2", "j3"],
    ),
    "two_roots": (link("a") + link("b") + joint("j1", "base", "a"), ["several roots"]),
    "dangling_joint": (link("a") + joint("j1", "base", "ghost"), ["joint 'j1'", "ghost"]),
    "duplicate_link": (link("a") + link("a") + joint("j1", "base", "a"), ["link 'a'", "same"]),
    "duplicate_joint": (
        link("a") + link("b") + joint("j1", "base", "a") + joint("j1", "a", "b"),
        ["joint 'j1'", "same name"],
    ),
    "no_moving_joint": (link("a") + joint("f", "base", "a", "fixed"), ["no moving joint"]),
}


@pytest.mark.parametrize("case", sorted(STRUCTURES))
def test_structure_is_not_a_tree(tmp_path, case):
    """Loops, several roots, a mimic of a joint that does not exist, dangling or duplicate
    names: refused, naming the joints or links involved (branches are trees: they load)."""
    body, fragments = STRUCTURES[case]
    refused(write(tmp_path, robot(body)), ModelFileError, *fragments)


def test_robot_without_name(tmp_path):
    """A <robot> without a name is refused by us, not by a KeyError inside yourdfpy."""
    refused(write(tmp_path, GOOD.replace(' name="r"', "")), ModelFileError, "<robot>", "name")


def test_too_many_joints_or_links(tmp_path):
    """A chain longer than MAX_DOF moving joints, or a file with more than MAX_LINKS links, is
    refused before any n x n (or n^3) array is built: memory stays bounded."""
    n = MAX_DOF + 1
    body = "".join(
        link(f"l{i}") + joint(f"j{i}", "base" if i == 0 else f"l{i - 1}", f"l{i}") for i in range(n)
    )
    refused(write(tmp_path, robot(body)), ModelStructureError, f"more than {MAX_DOF}")
    body = "".join(f'<link name="x{i}"/>' for i in range(MAX_LINKS)) + link("a")
    refused(write(tmp_path, robot(body)), ModelStructureError, f"more than {MAX_LINKS} links")


def test_shipped_and_good_files_still_load(tmp_path):
    """The checks refuse nothing legitimate: the shipped models, a URDF with visuals, colours,
    dynamics, mimic, comments, a processing instruction and an extension element load."""
    for name in ("pendulum", "arm", "crane"):
        assert bgcrane.load(name).dof >= 1
    extra = (
        '<material name="red"><color rgba="1 0 0 1"/></material>'
        + link("a").replace(
            "</link>",
            '<visual><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><mesh filename="a.stl" '
            'scale="0.001"/></geometry><material name="red"/></visual></link>',
        )
        + joint("j1", "base", "a", extra='<dynamics damping="0.1" friction="0"/>')
        + link("b")
        + joint("j2", "a", "b", "continuous", extra='<mimic joint="j1" multiplier="1"/>')
        + '<gazebo reference="a"><mu1>nan</mu1></gazebo><!-- a comment -->'
    )
    text = robot(extra, head='<?xml version="1.0"?><?some-tool hint?>')
    assert bgcrane.load(write(tmp_path, text, "good.urdf")).dof == 2


# ------------------------------------------------------------------ MJCF
def _mjcf(tmp_path, name, transform, *, source="pendulum"):
    """A shipped MJCF with transform applied to its text, written to tmp_path."""
    text = bgcrane.model_path(source, "mjcf").read_text()
    new = transform(text)
    assert new != text, "the transform did not apply"
    p = tmp_path / name
    p.write_text(new)
    return p


def _parse_mjcf(path):
    return parse_xml_safely(path, kind="MJCF")


MJCF_CASES = {
    "doctype": (
        lambda t: t.replace(
            '<mujoco model="pendulum">',
            '<!DOCTYPE m [<!ENTITY x SYSTEM "file:///etc/hostname">]><mujoco model="&x;">',
        ),
        ["<!DOCTYPE>"],
    ),
    "include": (
        lambda t: t.replace("<worldbody>", '<include file="other.xml"/><worldbody>'),
        ["include", "not allowed", "other.xml"],
    ),
    "absolute_mesh": (
        lambda t: t.replace(
            "<worldbody>", '<asset><mesh name="m" file="/etc/hostname"/></asset><worldbody>'
        ),
        ["asset / mesh 'm' / file", "/etc/hostname", "inside the model's directory"],
    ),
    "escaping_meshdir": (
        lambda t: t.replace('inertiafromgeom="false"', 'inertiafromgeom="false" meshdir="../.."'),
        ["compiler / meshdir", "../.."],
    ),
    "nan_pos": (
        lambda t: t.replace('pos="0 0 1.5"', 'pos="0 nan 1.5"'),
        ["worldbody / body 'rod' / pos", "finite", "0 nan 1.5"],
    ),
    "inf_mass": (
        lambda t: t.replace('mass="2"', 'mass="inf"'),
        ["body 'rod' / inertial / mass", "finite"],
    ),
    "overflow_gravity": (
        lambda t: t.replace('gravity="0 0 -9.81"', 'gravity="0 0 -1e999"'),
        ["option / gravity", "finite"],
    ),
    "wrong_root": (lambda t: bgcrane.model_path("arm").read_text(), ["<robot>", "<mujoco>"]),
}


@pytest.mark.parametrize("case", sorted(MJCF_CASES))
def test_mjcf_pre_parse(tmp_path, case):
    """MJCF text is checked before MuJoCo sees it: a DOCTYPE, an <include>, a file outside the
    model's directory, NaN/Inf in a number, or a wrong root element is refused, naming the
    element and the value (MuJoCo itself would read the files and compile NaN)."""
    transform, fragments = MJCF_CASES[case]
    p = _mjcf(tmp_path, f"{case}.xml", transform)
    refused(p, ModelFileError, *fragments, loader=_parse_mjcf)


def test_mjcf_pre_parse_accepts_shipped_and_names_like_inf(tmp_path):
    """The shipped MJCF files pass the pre-parse; a body named 'inf', referenced by name, and
    a relative mesh file inside the model directory are not mistaken for bad values."""
    for name in ("pendulum", "arm", "crane"):
        _parse_mjcf(bgcrane.model_path(name, "mjcf"))
    p = _mjcf(
        tmp_path,
        "named.xml",
        lambda t: (
            t.replace('name="rod"', 'name="inf"', 1)
            .replace('joint="hinge"', 'joint="nan"')
            .replace('name="hinge"', 'name="nan"')
            .replace(
                "<worldbody>", '<asset><mesh name="m" file="meshes/rod.stl"/></asset><worldbody>'
            )
        ),
    )
    _parse_mjcf(p)


def _backend():
    from validate.engines import mujoco_backend

    return mujoco_backend


@pytest.mark.parametrize("case", ["doctype", "include", "nan_pos", "inf_mass"])
def test_mujoco_backend_pre_parses(tmp_path, case):
    """validate.engines.mujoco_backend.load_model refuses the same files as the pre-parse, with the
    pre-parse's message (not MuJoCo's, and not after MuJoCo has read other files or compiled
    NaN)."""
    mb = _backend()
    transform, fragments = MJCF_CASES[case]
    p = _mjcf(tmp_path, f"{case}.xml", transform)
    if case == "include":
        (tmp_path / "other.xml").write_text("<mujoco/>")
    refused(p, ModelFileError, *fragments, loader=mb.load_model)


def _geometry_failures(mjcf, name="crane"):
    """The failing MJCF-vs-URDF checks of validate.stages.geometry, by quantity."""
    from validate.stages.geometry import geometry_checks

    checks, _ = geometry_checks(bgcrane.load(name), str(mjcf), samples=3, seed=0)
    return {c.name.split(": ", 1)[1]: c for c in checks if not c.passed}


@pytest.mark.parametrize("name", ["pendulum", "arm", "crane"])
def test_shipped_mjcf_mirrors_urdf(name):
    """The shipped MJCF files pass every body-by-body comparison with their URDF."""
    _backend()
    assert _geometry_failures(bgcrane.model_path(name, "mjcf"), name) == {}


MISMATCHES = {
    # transform of crane.xml, the failing quantity, the body or joint it must name
    "mass": (lambda t: t.replace('mass="5000"', 'mass="5050"'), "body mass [kg]", "body 'jib'"),
    "com": (
        lambda t: t.replace('<inertial pos="5.5 0 0"', '<inertial pos="5.5 0 0.25"'),
        "body COM in the world [m]",
        "body 'boom'",
    ),
    "inertia": (
        lambda t: t.replace('diaginertia="470 41870 42030"', 'diaginertia="470 41870 42130"'),
        "body inertia about its COM, world axes",
        "body 'jib'",
    ),
    "joint_anchor": (
        lambda t: t.replace('<body name="jib" pos="12 0 0">', '<body name="jib" pos="12.5 0 0">'),
        "joint anchor in the world [m]",
        "joint 'knuckle'",
    ),
    "joint_axis": (
        lambda t: t.replace(
            'name="knuckle" type="hinge" axis="0 -1 0"', 'name="knuckle" type="hinge" axis="0 1 0"'
        ),
        "joint axis in the world",
        "joint 'knuckle'",
    ),
}


@pytest.mark.parametrize("case", sorted(MISMATCHES))
def test_mjcf_body_differs_from_urdf(tmp_path, case):
    """An MJCF whose bodies differ from the URDF's (mass +50 kg, COM +0.25 m, inertia +100
    kg m^2, joint anchor +0.5 m, axis flipped) fails the geometry check of that quantity,
    which names the body or joint and gives the size of the difference; the mass check's
    relative error is exactly 50 kg over the largest moving mass (the 12000 kg column)."""
    _backend()
    transform, quantity, where = MISMATCHES[case]
    failed = _geometry_failures(_mjcf(tmp_path, "crane.xml", transform, source="crane"))
    assert quantity in failed, sorted(failed)
    check = failed[quantity]
    assert where in check.note
    assert check.error > 1e3 * check.tolerance  # an edit of a number, far above round-off
    if case == "mass":
        # the edit is exact in the file, so only the division rounds
        assert check.error == pytest.approx(50.0 / 12000.0, rel=1e-12)
        assert "5050" in check.note and "5000" in check.note


def test_mjcf_missing_joint_is_named(tmp_path):
    """An MJCF lacking one of the URDF's joints is refused with a ModelFileError naming it."""
    _backend()
    p = _mjcf(
        tmp_path,
        "crane.xml",
        lambda t: re.sub(  # the keyframe's qpos would no longer fit: drop it too
            "<keyframe>.*</keyframe>",
            "",
            t.replace('<joint name="knuckle" type="hinge" axis="0 -1 0" range="-2.3 0.2"/>', ""),
            flags=re.S,
        ),
        source="crane",
    )
    from validate.stages.geometry import geometry_checks

    with pytest.raises(ModelFileError, match="knuckle"):
        geometry_checks(bgcrane.load("crane"), str(p), samples=1)


def test_mujoco_compile_error_is_one_line(tmp_path):
    """An MJCF that passes the pre-parse but that MuJoCo rejects (an unknown attribute) gives a
    ModelFileError on one line (MuJoCo's own message spans several), so the CLI prints one."""
    mb = _backend()
    p = _mjcf(tmp_path, "bad_attr.xml", lambda t: t.replace('mass="2"', 'mass="2" heft="3"'))
    refused(p, ModelFileError, "MuJoCo cannot compile", "heft", loader=mb.load_model)
