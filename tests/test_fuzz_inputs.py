"""Property-based fuzzing of every text input but the robot files (issue 37, part 3): the sweep
spec, the FMU map, the RAO CSV, the equipment and hydraulics TOML, ``--sea`` and
``--scheduler``. Each input is accepted (and then holds sane values) or refused with a
BgcraneError, within LOAD_S; through the CLI, exit 2 and one line on stderr naming the file.

Fuzzed (cases per run, derandomized): sweep spec 300 mutated + 200 generated (38 accepted,
462 refused), FMU map 200 (45, 155), RAO CSV 200 mutated small + 20 mutated shipped + 150
generated (50, 320), equipment TOML 200 (37, 163), hydraulics TOML 200 (42, 158), --sea 200
(140 refused by argparse; of 60 checked 13 accepted, 47 refused), --scheduler 200 (9, 191),
and 6 CLI error paths in-process. The file runs in ~12 s. Slowest refusal measured: 95 ms
(an FMU map, fmpy reading the FMU's XML); the others 0.7-12 ms (print them with -s:
test_report_the_slowest).
"""

from __future__ import annotations

import math
import re
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bgcrane.errors import BgcraneError

from .fuzzing import edit_text

pytestmark = pytest.mark.engines  # the CLI and the FMU tools: both ranges (tests/test_ranges.py)

ROOT = Path(__file__).resolve().parent.parent
OSP = ROOT / "tests" / "data" / "osp_crane"


def fuzz(n: int):
    """Reproducible (derandomized, no example database), bounded settings; the deadline only
    catches a hang or a blow-up (a load takes 0.1-10 ms)."""
    return settings(
        max_examples=n,
        deadline=None,  # timed by the test itself (LOAD_S), also on the first run
        derandomize=True,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )


#: Wall-clock bound of one load or refusal [s] ("a few seconds" at most, the issue says).
LOAD_S = 2.0
#: The slowest call per input and outcome, and how many calls each, for the note (printed
#: by test_report_the_slowest).
SLOWEST: dict[tuple[str, str], float] = {}
COUNT: dict[tuple[str, str], int] = {}


def timed(kind: str, call):
    """Run call(): its value, or the BgcraneError it raised; anything else propagates. The
    call must finish within LOAD_S."""
    out = None
    start = time.perf_counter()
    try:
        out = call()
    except BgcraneError as exc:
        out = exc
        assert str(exc) and "\n" not in str(exc), str(exc)[:500]
    finally:
        took = time.perf_counter() - start
        key = (kind, "refused" if isinstance(out, BgcraneError) else "accepted")
        SLOWEST[key] = max(took, SLOWEST.get(key, 0.0))
        COUNT[key] = COUNT.get(key, 0) + 1
        assert took < LOAD_S, (kind, took)
    return out


# ---------------------------------------------------------------------------- mutations
#: Values that go wrong in the ways the issue lists: huge, NaN/inf, wrong types, deep
#: nesting, very long strings, the 9**9**9 of issue 37's formulas as text.
HOSTILE_VALUES = [
    "1e309",
    "-1e309",
    "9**9**9",
    "nan",
    "-nan",
    "inf",
    "+inf",
    "-inf",
    "1" + "0" * 400,  # an integer too large for a float
    "9" * 5000,  # beyond Python's 4 300-digit int conversion limit
    "-" + "9" * 30,
    "0x7fffffffffffffff",
    "1e-320",
    "5e-324",
    "1e300",
    "-1e300",
    "0",
    "-0.0",
    "-1",
    "1",
    "2",
    "1000000000000",
    "true",
    "false",
    '"text"',
    '""',
    "'x'",
    '"' + "x" * 100_000 + '"',
    '"\\u0000"',
    '"é\\n"',
    "[]",
    "[1, 2]",
    "[1.0, 2.0, 3.0]",
    '["a", 1]',
    "{}",
    "{ a = 1 }",
    "{ max = 1e309 }",
    "{ start = 1.0, stop = 1e300, step = 1e-300 }",
    "{ start = 1.0, stop = 2.0, num = 1000000000000 }",
    "{ start = 0.0, stop = 1e308, num = 3 }",
    "{ start = -1e308, stop = 1e308, step = 1.0 }",
    "1979-05-27T07:32:00Z",
    "07:32:00",
    "[" * 3000 + "]" * 3000,
    "{ a = " * 1500 + "1" + " }" * 1500,
]
#: Fragments inserted anywhere.
NASTY = [
    "\n[sweep]\n",
    "\n[axes]\n",
    "\n[[joint]]\n",
    "\n[[input]]\n",
    "\n[cylinders.x]\n",
    "\n[valves.x]\n",
    "\nzzz_unknown = 1\n",
    "[",
    "]",
    "=",
    '"',
    "'''",
    "#",
    "\x00",
    "\r",
    "\t",
    "\ufeff",
    ",",
    ",,,,",
    "\n" + "x" * 200_000 + "\n",
    "\nsurge,0,0.1,0.5,0\n",
    "\nroll,90,0.2,5.0,0\n",
    "\nheave,1e309,nan,inf,-inf\n",
    '"a,b"',
]
KEY_LINE = re.compile(r"^(\s*[A-Za-z0-9_.\"-]+\s*=\s*)(.*)$", re.M)


def _number_text():
    """Numbers as a file might hold them, from ordinary to hostile."""
    return st.one_of(
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
        st.floats(0.01, 100.0).map(lambda x: f"{x:.6g}"),
        st.integers(-5, 10**6).map(str),
        st.sampled_from(["nan", "inf", "-inf", "1e309", "0", "-0", "1e-320", "1" + "0" * 400]),
        st.sampled_from(["1e300", "-1e300", "1e200", "1e-300", "1e160", "1e-160", "1e100"]),
    )


@st.composite
def mutated(draw, bases: dict[str, str], *, toml: bool = True) -> bytes:
    """A base text with 1 to 4 edits: in TOML a key's value replaced (hostile, wrong type),
    a line dropped (a missing key or table), an unknown key added, a line repeated; anywhere
    a span cut, a fragment inserted, a number replaced, or the text truncated; encoded as
    UTF-8 or, one time in 20, with invalid bytes."""
    text = bases[draw(st.sampled_from(sorted(bases)))]
    kinds = ["cut", "insert", "number", "truncate", "random", "drop", "dup", "unknown"]
    if toml:
        kinds += ["value", "value", "value"]
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(kinds))
        n = len(text)
        i = draw(st.integers(0, n))
        lines = text.splitlines(keepends=True)
        k = draw(st.integers(0, max(0, len(lines) - 1)))
        edited = edit_text(draw, text, kind, i, nasty=NASTY, numbers=_number_text())
        if edited is not None:
            text = edited
        elif kind == "value":
            keys = list(KEY_LINE.finditer(text))
            if keys:
                m = keys[draw(st.integers(0, len(keys) - 1))]
                value = draw(st.sampled_from(HOSTILE_VALUES) | _number_text())
                text = text[: m.start(2)] + value + text[m.end(2) :]
        elif kind == "drop" and lines:
            text = "".join(lines[:k] + lines[k + 1 :])
        elif kind == "dup" and lines:
            text = "".join(lines[: k + 1] + lines[k:])
        elif kind == "unknown" and lines:
            extra = "zzz_unknown = 1\n" if toml else "pitch,0,0.5,0.1,0,extra\n"
            text = "".join([*lines[: k + 1], extra, *lines[k + 1 :]])
        else:
            text = text[:i]
    data = text.encode("utf-8", "surrogatepass")
    if draw(st.integers(0, 19)) == 0:
        data = data[: len(data) // 2] + b"\xff\xfe\xc3" + data[len(data) // 2 :]
    return data


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    """A scratch folder holding the OSP crane's FMU and robot files (for the maps)."""
    d = tmp_path_factory.mktemp("fuzz-inputs")
    for name in ("KnuckleBoomCrane.fmu", "knuckle_boom.urdf", "knuckle_boom.xml"):
        shutil.copy(OSP / name, d / name)
    # the one-off imports (fmpy, yourdfpy, scipy: ~1 s) paid here, outside the timing
    from bgcrane.offshore.operability import check_cases, load_spec
    from validate.stages.fmu_map import load_map

    load_map(OSP / "knuckle_boom.map.toml")
    check_cases(load_spec(ROOT / "examples" / "operability.toml"))
    return d


# ---------------------------------------------------------------------------- sweep spec
SMALL_SPEC = """[sweep]
duration_s = 10.0
dt_s = 0.01
settle_s = 2.0
stride = 5
seed = 3
wire_law = "smooth_cable"
batch_cases = 2

[axes]
hs_m = { start = 1.0, stop = 3.0, num = 3 }
tp_s = { start = 6.0, stop = 9.0, step = 1.5 }
heading_deg = [90.0, 180.0]
wire_m = [5.0, 8.0]
pose = [[0.0, 0.5, -0.6]]
ahc = [true, false]

[criteria]
sway_max_deg = { max = 5.0 }
tension_min_n = { min = 0.0, label = "taut" }
"""
SPEC_BASES = {"example": (ROOT / "examples" / "operability.toml").read_text(), "small": SMALL_SPEC}


def _check_spec(path: Path, data: bytes) -> None:
    """load_spec, then check_cases (what ``validate sweep`` does before any work): accepted
    with sane values, or refused with a BgcraneError, within LOAD_S."""
    from bgcrane.offshore.operability import AXES, check_cases, load_spec

    path.write_bytes(data)

    def load():
        spec = load_spec(path)
        check_cases(spec)
        return spec

    spec = timed("sweep spec", load)
    if isinstance(spec, BgcraneError):
        assert str(path) in str(spec)
        return
    assert set(spec.axes) == set(AXES) and spec.size >= 1 and spec.steps >= 1
    for name in ("hs_m", "tp_s", "heading_deg", "payload_kg", "wire_m"):
        assert all(math.isfinite(v) for v in spec.axes[name]), name
    assert all(math.isfinite(x) for pose in spec.axes["pose"] for x in pose)
    assert 0 < spec.dt_s <= spec.duration_s < math.inf and 0 <= spec.settle_s < spec.duration_s
    assert all(math.isfinite(c.limit) for c in spec.criteria)
    assert len(spec.digest()) == 64  # JSON of finite values only (allow_nan=False)


@fuzz(300)
@given(data=mutated(SPEC_BASES))
def test_mutated_sweep_spec_loads_or_raises_our_error(workdir, data):
    """Mutated sweep specs: load (and pass check_cases) with finite values, or a
    BgcraneError naming the file; nothing else, within LOAD_S."""
    _check_spec(workdir / "mutated-spec.toml", data)


@st.composite
def generated_spec(draw) -> bytes:
    """A structurally random spec: durations, steps and axes drawn from ordinary and hostile
    number texts, axes as lists or ranges (num or step), random criteria."""
    num = _number_text()
    ordinary = draw(st.booleans())

    def value(ordinary_values):
        return draw(st.sampled_from(ordinary_values) if ordinary else num)

    def axis(lo, hi):
        form = draw(st.sampled_from(["list", "num", "step"]))
        if form == "list":
            items = draw(st.lists(st.floats(lo, hi) if ordinary else num, min_size=0, max_size=4))
            return "[" + ", ".join(map(str, items)) + "]"
        a, b = (lo, hi) if ordinary else (draw(num), draw(num))
        if form == "num":
            return f"{{ start = {a}, stop = {b}, num = {value(['1', '2', '5'])} }}"
        return f"{{ start = {a}, stop = {b}, step = {value(['0.5', '1.0', '2.5'])} }}"

    lines = [
        "[sweep]",
        f"duration_s = {value(['10.0', '20.0'])}",
        f"dt_s = {value(['0.01', '0.001', '0.5'])}",
    ]
    if draw(st.booleans()):
        lines.append(f"settle_s = {value(['0.0', '1.0', '5.0'])}")
    for key, ordinary_values in (("stride", ["1", "10"]), ("seed", ["0", "7"])):
        if draw(st.booleans()):
            lines.append(f"{key} = {value(ordinary_values)}")
    lines += [
        "[axes]",
        f"hs_m = {axis(0.5, 5.0)}",
        f"tp_s = {axis(5.0, 12.0)}",
        f"heading_deg = {axis(0.0, 350.0)}",
    ]
    if draw(st.booleans()):
        lines.append(f"payload_kg = {axis(1000.0, 30000.0)}")
    if draw(st.booleans()):
        lines.append(f"wire_m = {axis(3.0, 20.0)}")
    lines.append("[criteria]")
    for qty in draw(st.lists(st.sampled_from(["daf", "sway_max_deg", "snaps", "bogus"]),
                             min_size=0, max_size=3, unique=True)):  # fmt: skip
        lines.append(f"{qty} = {{ {draw(st.sampled_from(['max', 'min']))} = {value(['1.0'])} }}")
    return "\n".join(lines).encode()


@fuzz(200)
@given(data=generated_spec())
def test_generated_sweep_spec_loads_or_raises_our_error(workdir, data):
    """Structurally random specs (hostile numbers in durations, steps, ranges): load with
    finite values or raise a BgcraneError, within LOAD_S."""
    _check_spec(workdir / "generated-spec.toml", data)


# ---------------------------------------------------------------------------- FMU map
MAP_BASES = {"osp": (OSP / "knuckle_boom.map.toml").read_text()}


@fuzz(200)
@given(data=mutated(MAP_BASES))
def test_mutated_fmu_map_loads_or_raises_our_error(workdir, data):
    """Mutated maps of the OSP crane's FMU (beside it, so the map's own file names count):
    load with finite numbers, or a BgcraneError naming the map or a file it names."""
    from validate.stages.fmu_map import load_map

    path = workdir / "mutated.map.toml"
    path.write_bytes(data)
    fmap = timed("FMU map", lambda: load_map(path))
    if isinstance(fmap, BgcraneError):
        return
    numbers = [fmap.gravity_m_s2, fmap.step_s, fmap.duration_s, fmap.timeout_s]
    numbers += [x for j in fmap.joints for x in (j.scale, j.offset)]
    numbers += [x for i in fmap.inputs for x in i.values() if isinstance(x, float)]
    numbers += list(fmap.parameters.values())
    assert all(math.isfinite(x) for x in numbers)
    assert fmap.step_s > 0 and fmap.duration_s > 0 and fmap.timeout_s > 0
    assert [j.name for j in fmap.joints] == ["slew", "luff", "knuckle"]


# ---------------------------------------------------------------------------- RAO CSV
RAO_HEADER = "dof,heading_deg,omega_rad_s,amplitude,phase_rad\n"
RAO_DOFS = ("surge", "sway", "heave", "roll", "pitch", "yaw")


def _small_rao(headings=(0.0, 90.0), omegas=(0.2, 0.6, 1.0)) -> str:
    rows = [
        f"{dof},{h:g},{w:g},{0.1 * (d + 1) * w:.4g},{0.3 * d - h / 100:.4g}\n"
        for d, dof in enumerate(RAO_DOFS)
        for h in headings
        for w in omegas
    ]
    return "# a small table\n" + RAO_HEADER + "".join(rows)


def _rao_bases() -> dict[str, str]:
    from bgcrane.sea.waves import default_rao_path

    shipped = default_rao_path().read_text()
    return {"small": _small_rao(), "small2": _small_rao((45.0,), (0.3, 0.9)), "shipped": shipped}


RAO_BASES = _rao_bases()


def _check_rao(path: Path, data: bytes) -> None:
    from bgcrane.sea.waves import load_rao_csv

    path.write_bytes(data)
    table = timed("RAO CSV", lambda: load_rao_csv(path))
    if isinstance(table, BgcraneError):
        assert path.name in str(table)
        return
    assert table.omega_rad_s.size >= 2 and table.heading_deg.size >= 1
    assert np.all(np.diff(table.omega_rad_s) > 0) and np.all(np.diff(table.heading_deg) > 0)
    assert np.all(np.isfinite(table.rao)) and table.rao.shape[0] == 6


@fuzz(200)
@given(data=mutated({"small": RAO_BASES["small"], "small2": RAO_BASES["small2"]}, toml=False))
def test_mutated_rao_csv_loads_or_raises_our_error(workdir, data):
    """Mutated small RAO tables: a table of finite, increasing grids, or a BgcraneError
    naming the file, within LOAD_S."""
    _check_rao(workdir / "mutated-rao.csv", data)


@fuzz(20)
@given(data=mutated({"shipped": RAO_BASES["shipped"]}, toml=False))
def test_mutated_shipped_rao_csv_loads_or_raises_our_error(workdir, data):
    """The same on the shipped table (0.35 MB, ~0.1 s a parse: fewer cases)."""
    _check_rao(workdir / "mutated-shipped-rao.csv", data)


@st.composite
def generated_rao(draw) -> bytes:
    """A grid of random size whose fields are drawn from ordinary and hostile numbers; rows
    now and then dropped, repeated with another value, or shuffled."""
    headings = draw(st.lists(st.sampled_from([0.0, 45.0, 90.0, 180.0, 359.0]), min_size=1,
                             max_size=3, unique=True))  # fmt: skip
    omegas = draw(st.lists(st.sampled_from([0.1, 0.3, 0.5, 1.0, 2.0]), min_size=1, max_size=4,
                           unique=True))  # fmt: skip
    hostile = draw(st.integers(0, 2)) == 0
    rows = []
    for dof in RAO_DOFS:
        for h in headings:
            for w in omegas:
                fields = [dof, f"{h:g}", f"{w:g}", "0.5", "0.1"]
                if hostile and draw(st.integers(0, 5)) == 0:
                    fields[draw(st.integers(0, 4))] = draw(_number_text() | st.text(max_size=5))
                rows.append(",".join(fields) + "\n")
    if rows and draw(st.integers(0, 4)) == 0:
        rows.pop(draw(st.integers(0, len(rows) - 1)))
    if rows and draw(st.integers(0, 4)) == 0:
        row = rows[draw(st.integers(0, len(rows) - 1))].split(",")
        rows.append(",".join([*row[:3], "0.25", "0.7"]) + "\n")  # the same point again
    if draw(st.booleans()):
        rows = draw(st.permutations(rows))
    return (RAO_HEADER + "".join(rows)).encode()


@fuzz(150)
@given(data=generated_rao())
def test_generated_rao_csv_loads_or_raises_our_error(workdir, data):
    """Random grids with hostile fields, missing and repeated points: a table or a
    BgcraneError, within LOAD_S."""
    _check_rao(workdir / "generated-rao.csv", data)


# ---------------------------------------------------------------------------- equipment
def _equipment_bases() -> dict[str, str]:
    from bgcrane.hydraulics.parameters import hydraulics_path
    from bgcrane.io.equipment import equipment_path

    return {"equipment": equipment_path().read_text(), "hydraulics": hydraulics_path().read_text()}


EQUIPMENT_BASES = _equipment_bases()


@fuzz(200)
@given(data=mutated({"equipment": EQUIPMENT_BASES["equipment"]}))
def test_mutated_equipment_loads_or_raises_our_error(workdir, data):
    """Mutated equipment files: typed equipment with finite, positive values (so its
    derived stiffness and damping are finite), or a BgcraneError naming the file."""
    from bgcrane.io.equipment import load_equipment

    path = workdir / "mutated-equipment.toml"
    path.write_bytes(data)
    eq = timed("equipment TOML", lambda: load_equipment(path))
    if isinstance(eq, BgcraneError):
        assert path.name in str(eq)
        return
    values = [eq.slew_motor.max_torque_n_m, eq.payload.mass_kg, eq.payload.radius_m]
    values += [eq.wire.diameter_m, eq.wire.e_modulus_pa, eq.wire.unstretched_length_m]
    values += [c.max_force_n for c in eq.cylinders.values()]
    values += [x for c in eq.cylinders.values() for x in (*c.base_point_m, *c.rod_point_m)]
    assert all(math.isfinite(x) for x in values), values
    _ = eq.wire.stiffness_n_m, eq.wire_damping_n_s_m, eq.payload.inertia_kg_m2  # no overflow


@fuzz(200)
@given(data=mutated({"hydraulics": EQUIPMENT_BASES["hydraulics"]}))
def test_mutated_hydraulics_loads_or_raises_our_error(workdir, data):
    """Mutated hydraulics files (against the shipped equipment): parameters that are finite,
    or a BgcraneError naming the file."""
    from dataclasses import asdict

    from bgcrane.hydraulics.loader import load_hydraulics
    from bgcrane.io.equipment import load_equipment

    eq = load_equipment()
    path = workdir / "mutated-hydraulics.toml"
    path.write_bytes(data)
    hyd = timed("hydraulics TOML", lambda: load_hydraulics(path, equipment=eq))
    if isinstance(hyd, BgcraneError):
        assert path.name in str(hyd)
        return

    def floats(obj):
        if isinstance(obj, float):
            yield obj
        elif isinstance(obj, dict):
            for v in obj.values():
                yield from floats(v)

    parts = [hyd.oil, hyd.pump, hyd.relief, *hyd.valves.values(), *hyd.cylinders.values()]
    parts += [
        *hyd.counterbalance.values(),
        *(p for p in (hyd.slew_motor, hyd.anti_cavitation) if p),
    ]
    values = [x for p in parts for x in floats(asdict(p))]
    assert values and all(math.isfinite(x) for x in values)
    assert all(math.isfinite(c.area_a_m2) and c.area_a_m2 > 0 for c in hyd.cylinders.values())


# ---------------------------------------------------------------------------- --sea
SEA_TEXT = st.one_of(
    st.sampled_from(["2.5", "8", "0.5", "12", "20", "1", "30"]),
    _number_text(),
    st.sampled_from(HOSTILE_VALUES[:20]),
    st.text(max_size=6),
)


@fuzz(200)
@given(hs=SEA_TEXT, tp=SEA_TEXT, heading=SEA_TEXT | st.sampled_from(["90", "180", "-30"]))
def test_sea_is_parsed_and_checked_or_refused(hs, tp, heading):
    """``--sea HS TP --heading DEG`` as the CLI reads it (its parser, then the scenario's
    check at the start of a run): a sea of finite, nonzero waves, or argparse's usage error
    (exit 2) or a BgcraneError, within LOAD_S."""
    from bgcrane.scenarios import vessel_irregular
    from validate.cli import build_parser

    parser = build_parser()
    parser.exit = _raise_exit  # the usage error's exit status, without stderr noise
    parser.print_usage = lambda *a, **k: None
    try:
        args = parser.parse_args(["--model", "crane", "--sea", hs, tp, "--heading", heading])
    except _Exit as exc:
        assert exc.status == 2
        return
    sc = timed("--sea", lambda: vessel_irregular(*args.sea, heading_deg=args.heading,
                                                 duration_s=1.0))  # fmt: skip
    if isinstance(sc, BgcraneError):
        return
    sea = sc.vessel
    assert np.all(np.isfinite(sea.amplitude_m)) and sea.amplitude_m.max() > 0
    assert np.all(np.isfinite(np.concatenate(sea.dofs(0.5))))


class _Exit(Exception):
    def __init__(self, status):
        self.status = status


def _raise_exit(status=0, message=None):
    raise _Exit(status)


def test_the_sea_fuzzers_starting_points_are_accepted():
    """The default sea state and a few ordinary ones give a sea (so the fuzz test above does
    not pass on refusals alone)."""
    from bgcrane.scenarios import vessel_irregular

    for hs, tp, heading in ((2.5, 8.0, 90.0), (1.0, 6.0, 180.0), (4.0, 12.0, -30.0)):
        sea = vessel_irregular(hs, tp, heading_deg=heading, duration_s=1.0).vessel
        assert sea.amplitude_m.max() > 0


# ---------------------------------------------------------------------------- --scheduler
SCHEDULER_TEXT = st.one_of(
    st.sampled_from(
        [
            "inline",
            "tcp://127.0.0.1:8786",
            "tcp://host:8786",
            "host:8786",
            "ws://h:1",
            "tcp://[::1]:8786",
            "tls://h:1",
            "ucx://h:1",
            "inproc://x",
            "xyz://h:1",
            "tcp://",
            ":",
            "tcp://h:abc",
            "tcp://h:99999999",
            "tcp://[::1",
            "",
            " ",
            "\x00",
            "tcp://" + "a" * 300 + ":1",
            "tcp://h:1/path",
            "tcp://h:-1",
        ]
    ),
    st.text(max_size=30),
    st.builds(
        lambda s, h, p: f"{s}{h}:{p}",
        st.sampled_from(["tcp://", "", "ws://", "tls://"]),
        st.text(max_size=8),
        st.text("0123456789-x", max_size=7),
    ),
)


@fuzz(200)
@given(address=SCHEDULER_TEXT)
def test_scheduler_address_is_checked_or_refused(address):
    """``--scheduler ADDRESS``: a well-formed address is returned unchanged, anything else
    is an InputError naming the flag, before any connection; within LOAD_S."""
    from bgcrane.errors import InputError
    from validate.sweep_spec import check_scheduler

    out = timed("--scheduler", lambda: check_scheduler(address))
    if isinstance(out, BgcraneError):
        assert isinstance(out, InputError) and out.argument == "--scheduler"
        return
    assert out == address


def test_ordinary_scheduler_addresses_are_accepted():
    """What README and the sweep's help name passes the check."""
    from validate.sweep_spec import check_scheduler

    for address in ("inline", "tcp://127.0.0.1:8786", "tcp://node-3.cluster:8786", "h:1",
                    "tcp://[::1]:8786", "ws://10.0.0.2:8786"):  # fmt: skip
        assert check_scheduler(address) == address


# ---------------------------------------------------------------------------- bases load
def test_every_base_input_is_accepted(workdir):
    """The fuzzers' starting points load (so a loader that refused everything would fail
    here, not pass the fuzz tests on refusals alone)."""
    from bgcrane.hydraulics.loader import load_hydraulics
    from bgcrane.io.equipment import load_equipment
    from bgcrane.offshore.operability import check_cases, load_spec
    from bgcrane.sea.waves import load_rao_csv
    from validate.stages.fmu_map import load_map

    for name, text in SPEC_BASES.items():
        path = workdir / f"base-{name}.toml"
        path.write_text(text)
        check_cases(load_spec(path))
    path = workdir / "base.map.toml"
    path.write_text(MAP_BASES["osp"])
    assert len(load_map(path).joints) == 3
    for name, text in RAO_BASES.items():
        path = workdir / f"base-{name}.csv"
        path.write_text(text)
        assert load_rao_csv(path).rao.shape[0] == 6
    path = workdir / "base-equipment.toml"
    path.write_text(EQUIPMENT_BASES["equipment"])
    eq = load_equipment(path)
    path = workdir / "base-hydraulics.toml"
    path.write_text(EQUIPMENT_BASES["hydraulics"])
    assert load_hydraulics(path, equipment=eq).cylinders


def test_the_generated_specs_and_tables_include_accepted_ones(workdir):
    """generated_spec and generated_rao are not generators of refusals only: among their
    first examples some load."""
    from hypothesis import find

    from bgcrane.offshore.operability import load_spec
    from bgcrane.sea.waves import load_rao_csv

    def loads(loader, path):
        def ok(data: bytes) -> bool:
            path.write_bytes(data)
            try:
                loader(path)
            except BgcraneError:
                return False
            return True

        return ok

    quick = settings(max_examples=200, database=None, derandomize=True)
    find(generated_spec(), loads(load_spec, workdir / "found.toml"), settings=quick)
    find(generated_rao(), loads(load_rao_csv, workdir / "found.csv"), settings=quick)


# ---------------------------------------------------------------------------- the CLI
def _one_line(capsys, status, *fragments):
    _out, err = capsys.readouterr()
    assert status == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err[:2000]
    assert "Traceback" not in err and "error" in lines[0]
    for f in fragments:
        assert f in lines[0], (f, lines[0][:500])
    return lines[0]


CLI_CASES = {
    "spec nested": ("sweep", "spec.toml", "x = " + "[" * 3000 + "]" * 3000, "spec.toml"),
    "spec huge num": (
        "sweep",
        "spec.toml",
        SMALL_SPEC.replace("num = 3", "num = 1000000000000"),
        "axes.hs_m.num",
    ),
    "map big int": (
        "map",
        "bad.map.toml",
        MAP_BASES["osp"].replace("timeout_s = 120", "timeout_s = 1" + "0" * 400),
        "[fmu] timeout_s",
    ),
    "rao not utf-8": (
        "rao",
        "bad.csv",
        RAO_BASES["small"].replace("surge", "s\udcffrge"),
        "bad.csv",
    ),
    "sea overflow": ("sea", None, None, "hs_m"),
    "scheduler tls": ("scheduler", None, None, "--scheduler"),
}


@pytest.mark.parametrize("case", sorted(CLI_CASES))
def test_the_cli_refuses_bad_input_with_one_line_exit_2(workdir, tmp_path, capsys, case):
    """Through ``validate``'s main (in-process): exit 2 and one line on stderr naming the
    file or flag and the element, no traceback, within LOAD_S."""
    from validate.cli import main

    how, name, text, fragment = CLI_CASES[case]
    if name:
        path = (workdir if how == "map" else tmp_path) / name
        path.write_bytes(text.encode("utf-8", "surrogateescape"))
    spec = tmp_path / "ok.toml"
    spec.write_text(SMALL_SPEC)
    argv = {
        "sweep": lambda: ["sweep", str(tmp_path / "spec.toml"), "--out", str(tmp_path / "o")],
        "map": lambda: ["--fmu", str(workdir / "KnuckleBoomCrane.fmu"), "--map", str(path)],
        "rao": lambda: ["--model", "crane", "--rao", str(path), "--no-report"],
        "sea": lambda: ["--model", "crane", "--sea", "1e300", "8", "--no-report"],
        "scheduler": lambda: [
            "sweep",
            str(spec),
            "--scheduler",
            "tls://h:1",
            "--out",
            str(tmp_path / "o"),
        ],
    }[how]()
    start = time.perf_counter()
    status = main(argv)
    assert time.perf_counter() - start < LOAD_S + 1.0  # first call pays imports
    _one_line(capsys, status, fragment)
    assert not (tmp_path / "o").exists()  # nothing written


def test_report_the_slowest(capsys):
    """Not a check: prints the slowest call per input of this run (for the note; -s)."""
    with capsys.disabled():
        for (kind, what), took in sorted(SLOWEST.items()):
            n = COUNT[kind, what]
            print(f"\n{kind}: {n} {what}, the slowest {took * 1000:.1f} ms", end="")
