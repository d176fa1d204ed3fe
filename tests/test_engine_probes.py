"""The engine probes: which wire law the installed MuJoCo applies, measured, not assumed."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

import bgcrane
from bgcrane.errors import EngineError, ModelFileError
from bgcrane.io.equipment import load_equipment
from validate.engines import probes as engine_probes
from validate.engines.mujoco_backend import load_model

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)


def _cable(spring: float, damper: float) -> float:
    """MuJoCo's cable tension as its computation chapter ("Cables") prints it."""
    if spring <= 0.0:
        return 0.0
    if damper <= 0.0:
        return spring * (1.0 + damper / math.sqrt(spring**2 + damper**2))
    return spring * (1.0 + 2.0 * damper / math.sqrt(4.0 * spring**2 + damper**2))


def test_probe_names_one_law_and_its_numbers_fit_it():
    """On a cable ("0 L") the installed MuJoCo applies exactly one of the two laws it has had,
    and every probed tension equals that law as written here (to 1e-12 of the state's force
    scale); the other law misses at least one state by more than 10 % of S."""
    p = engine_probes.probe_wire_law(4.0e6, 1.4e5, (0.0, 15.0))
    assert p.matches == (p.law,) and p.law in ("smooth_cable", "slack_damped")
    worst_other = 0.0
    for st in p.states:
        s, d = st["spring_n"], st["damper_n"]
        laws = {"smooth_cable": _cable(s, d), "slack_damped": s + d}
        scale = max(s, abs(d))
        assert abs(st["tension_n"] - laws[p.law]) <= 1e-12 * scale, st
        other = next(v for k, v in laws.items() if k != p.law)
        worst_other = max(worst_other, abs(st["tension_n"] - other) / max(s, 1e-300))
    assert worst_other > 0.1


def test_probe_agrees_with_the_engine_version_claim():
    """MuJoCo's changelog says cables changed in 4.1.0: the probe and the version agree (this
    test documents the fact; the harness itself never reads the version)."""
    import mujoco

    major, minor = (int(x) for x in mujoco.__version__.split(".")[:2])
    law = engine_probes.probe_wire_law().law
    assert law == ("smooth_cable" if (major, minor) >= (4, 1) else "slack_damped")


def test_eps_lower_bound_keeps_the_old_law():
    """springlength "1e-6 L" is not a cable, in every version: the old law (MuJoCo 4.1's
    migration note)."""
    assert engine_probes.probe_wire_law(1e4, 1e3, (1e-6, 1.0)).law == "slack_damped"


def test_undamped_wire_cannot_tell_the_laws_apart():
    """Without damping the three laws coincide (T = k x when taut, 0 slack): the probe says
    so instead of guessing."""
    p = engine_probes.probe_wire_law(1e4, 0.0, (0.0, 1.0))
    assert set(p.matches) == {"physical", "smooth_cable", "slack_damped"}


def test_unknown_law_is_an_engine_error(monkeypatch):
    """If the engine applied a law bgcrane does not know, the probe raises an EngineError that
    gives the measured tensions (here: every known law made to predict 1 N too much)."""
    real = engine_probes.tension
    monkeypatch.setattr(engine_probes, "tension", lambda *a: real(*a) + 1.0)
    with pytest.raises(EngineError, match=r"does not know .*taut, lengthening fast: T = "):
        engine_probes.probe_wire_law(1e4, 1e3, (0.0, 1.0))


def test_crane_wire_probe_uses_the_wire_tendon():
    """The crane's probe reads the wire tendon's own k, c and springlength from the MJCF."""
    p = engine_probes.engine_wire_law("crane")
    eq = load_equipment()
    assert p.stiffness_n_m == pytest.approx(eq.wire.stiffness_n_m, rel=1e-15)
    assert p.damping_n_s_m == pytest.approx(eq.wire_damping_n_s_m, rel=1e-15)
    assert p.springlength_m == (0.0, eq.wire.unstretched_length_m)
    assert p.as_dict()["law"] == p.law and len(p.as_dict()["states"]) == 6


def _undamped_stiffless_cable(tmp_path: Path) -> Path:
    src = bgcrane.model_path("crane", "mjcf").read_text()
    assert 'name="wire" stiffness="' in src
    text = src.replace('name="wire" stiffness="4071504.0790523714"', 'name="wire" stiffness="0"')
    assert text != src
    path = tmp_path / "crane.xml"
    path.write_text(text)
    return path


def test_cable_with_damping_but_no_stiffness_is_refused(tmp_path):
    """A cable with zero stiffness but damping means no force at all on MuJoCo >= 4.1 and a
    damper force slack or taut before: refused before any comparison, naming the tendon."""
    path = _undamped_stiffless_cable(tmp_path)
    with pytest.raises(ModelFileError, match=r"tendon 'wire'.*stiffness 0, damping 142680"):
        load_model(path)


def test_cable_with_damping_but_no_stiffness_is_one_line_from_the_cli(tmp_path):
    """The CLI reports that file on one line naming the tendon, exit status 2."""
    path = _undamped_stiffless_cable(tmp_path)
    urdf = bgcrane.model_path("crane")
    proc = subprocess.run(
        [
            *(sys.executable, "-m", "validate.cli", "--urdf", str(urdf), "--mjcf", str(path)),
            *("--no-report", "--samples", "10", "--quiet"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 2, proc.stderr
    lines = [x for x in proc.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and "tendon 'wire'" in lines[0] and "Traceback" not in proc.stderr
