"""The crane exported as an FMI 2.0 co-simulation FMU: built by the command with the system's
C compiler, valid for fmpy, and equal to the native compiled rollout."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from bgcrane.control.lift import LIFT_START, HoldController
from bgcrane.crane.rollout import CraneRollout
from bgcrane.crane.system import CraneSystem
from validate.cli import main
from validate.engines.fmu_variables import VARIABLES

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

_STATE = ("slew", "luff", "knuckle", "payload_x", "payload_y", "payload_z")
# The FMU's RK4 over 2 s (the ball thrown up: the wire goes slack and snaps) against the
# compiled rollout, the same traced right-hand side: measured 1.1e-14 (rad, m).
FMU_BOUND = 1e-12


@pytest.fixture(scope="module")
def fmu(crane_fmu):
    """The session's export of the crane (tests/conftest.py)."""
    return crane_fmu


def test_the_fmu_is_valid_and_complete(fmu):
    assert validate_fmu(str(fmu)) == []
    names = set(zipfile.ZipFile(fmu).namelist())
    assert {
        "modelDescription.xml",
        "binaries/linux64/bgcrane_crane.so",
        "sources/bgcrane_crane.c",
        "sources/fmi2Functions.h",
        "extra/OspModelDescription.xml",
    } <= names
    md = read_model_description(str(fmu))
    assert md.coSimulation.modelIdentifier == "bgcrane_crane"
    causality = {v.name: v.causality for v in md.modelVariables}
    # OSP's convention: efforts in, flows out
    assert causality["slew_torque"] == "input" and causality["slew_rate"] == "output"
    assert causality["boom_cylinder_force"] == "input"
    assert causality["boom_cylinder_rate"] == "output"
    assert [v.name for v in md.modelVariables] == [v[0] for v in VARIABLES]
    # the vessel's motion: NED position and zyx Euler angles, their rates and accelerations
    for n in ("north", "east", "down", "roll", "pitch", "yaw"):
        for kind in ("", "rate.", "accel."):
            assert causality[f"vessel.{kind}{n}"] == "input"
    # OspModelDescription.xml names only the FMU's variables, the vessel's among them
    import xml.etree.ElementTree as ET

    osp = ET.fromstring(zipfile.ZipFile(fmu).read("extra/OspModelDescription.xml"))
    refs = {e.get("ref") for e in osp.iter() if e.tag.endswith("Variable")}
    assert refs <= set(causality) and {n for n in causality if n.startswith("vessel.")} <= refs


def test_the_fmu_runs_the_native_rollout(fmu):
    system = CraneSystem(wire_semantics="physical")
    q0, v0 = system.hanging_state(LIFT_START)
    v0 = v0.copy()
    v0[5] = 2.0  # thrown up 2 m/s: slack, then a snap
    u = HoldController()(0.0, q0, v0)
    names = ("slew_torque", "boom_cylinder_force", "jib_cylinder_force")
    start = dict(zip(names, u.tolist(), strict=True))
    start["start.v.payload_z"] = 2.0
    outputs = [f"q.{n}" for n in _STATE] + ["wire_tension", "tip_z", "boom_cylinder_rate"]
    res = simulate_fmu(
        str(fmu), stop_time=2.0, output_interval=1e-3, start_values=start, output=outputs
    )
    native = CraneRollout(system).rollout(q0, v0, dt_s=1e-3, duration_s=2.0, u=u)
    q = np.column_stack([res[f"q.{n}"] for n in _STATE])
    assert q.shape == native["q"][0].shape
    assert np.max(np.abs(q - native["q"][0])) < FMU_BOUND
    assert res["wire_tension"].min() == 0.0 and res["wire_tension"].max() > 1.5e5
    # the outputs are the native system's: the sheave's height and a cylinder's rate
    k = 1234
    qk, vk = native["q"][0][k], native["v"][0][k]
    tip, _ = system.tip(qk[:3])
    assert res["tip_z"][k] == pytest.approx(tip[2], abs=1e-12)
    rate = system.transformer(qk[:3])[1, 1] * vk[1]
    assert res["boom_cylinder_rate"][k] == pytest.approx(rate, rel=1e-12, abs=1e-15)


def _vessel_run(fmu, ned_motion, q0, v0, *, h=1e-3, steps=2000, out=None, controller=None):
    """The FMU in a master loop: the vessel inputs (NED) from ``ned_motion`` and the efforts
    of ``controller`` (on the FMU's state; None: no efforts) at each communication point.
    Returns the outputs ``out`` (default q.*) per point."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    from validate.engines.fmu_variables import VESSEL_DOFS

    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(fmu)),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="v",
    )
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    names = [f"start.{k}.{n}" for k in "qv" for n in _STATE]
    slave.setReal([vr[n] for n in names], [*q0, *v0])
    ves = [vr[f"vessel.{kind}{n}"] for kind in ("", "rate.", "accel.") for n in VESSEL_DOFS]

    def inputs(t):
        return [float(x) for part in ned_motion.dofs(t) for x in part]

    slave.setReal(ves, inputs(0.0))
    slave.exitInitializationMode()
    out_vr = [vr[n] for n in (out or [f"q.{n}" for n in _STATE])]
    state_vr = [vr[f"{k}.{n}"] for k in "qv" for n in _STATE]
    effort_vr = [vr[n] for n in ("slew_torque", "boom_cylinder_force", "jib_cylinder_force")]
    rows = [slave.getReal(out_vr)]
    for k in range(steps):
        slave.setReal(ves, inputs(k * h))
        if controller is not None:
            y = np.array(slave.getReal(state_vr))
            slave.setReal(effort_vr, [float(x) for x in controller(k * h, y[:6], y[6:])])
        slave.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        rows.append(slave.getReal(out_vr))
    slave.terminate()
    slave.freeInstance()
    return np.array(rows)


def test_the_fmu_on_a_moving_vessel_is_the_native_vessel_rollout(fmu):
    """The vessel inputs (NED, their rates and accelerations) set at every communication
    point from a motion of constant accelerations, which the FMU's extrapolation over a step
    holds exactly, and the hold controller's efforts on the FMU's state at each point (as the
    kernel evaluates it at each step's start): the FMU equals the compiled vessel rollout
    (the same traced functions) over 2 s with the payload swinging (measured 3.1e-15; bound
    as the fixed crane's)."""
    from bgcrane.offshore.vessel_rollout import VesselRollout
    from bgcrane.sea.vessel import MSS_TO_Z_UP, QuadraticMotion

    rate = np.array([0.5, 0.2, -0.3, 0.01, 0.02, -0.015])
    accel = np.array([0.1, -0.2, 0.4, -0.02, 0.01, 0.005])
    ned = QuadraticMotion(np.zeros(6), rate, accel)
    z_up = QuadraticMotion(np.zeros(6), MSS_TO_Z_UP * rate, MSS_TO_Z_UP * accel)
    system = CraneSystem(wire_semantics="physical", vessel=z_up)
    q0, v0 = system.hanging_state(LIFT_START)
    got = _vessel_run(fmu, ned, q0, v0, controller=HoldController())
    native = VesselRollout(system, controller=HoldController()).run(
        q0, v0, dt_s=1e-3, duration_s=2.0
    )
    assert got.shape == native["q"].shape
    assert np.max(np.abs(got - native["q"])) < FMU_BOUND
    assert np.ptp(native["q"][:, 3]) > 0.1 and np.ptp(native["q"][:, 5]) > 0.5  # it swings


def test_the_vessel_inputs_are_ned(fmu):
    """Independent of the code's sign table: the ship raised 0.5 m (down = −0.5) lifts the
    sheave 0.5 m; yawed 0.1 rad (NED: towards starboard, clockwise seen from above) turns it
    by −0.1 rad about bgcrane's z-up axis."""
    from bgcrane.sea.vessel import QuadraticMotion

    system = CraneSystem(wire_semantics="physical")
    q0, v0 = system.hanging_state(LIFT_START)
    tip = ["tip_x", "tip_y", "tip_z"]
    rest = _vessel_run(fmu, QuadraticMotion(), q0, v0, steps=0, out=tip)[0]
    raised = QuadraticMotion([0, 0, -0.5, 0, 0, 0])
    lifted = _vessel_run(fmu, raised, q0, v0, steps=0, out=tip)[0]
    assert lifted == pytest.approx([rest[0], rest[1], rest[2] + 0.5], abs=1e-12)
    yawed = _vessel_run(fmu, QuadraticMotion([0, 0, 0, 0, 0, 0.1]), q0, v0, steps=0, out=tip)[0]
    c, s = np.cos(-0.1), np.sin(-0.1)
    turned = [c * rest[0] - s * rest[1], s * rest[0] + c * rest[1], rest[2]]
    assert yawed == pytest.approx(turned, abs=1e-12)
    # Over one communication step of 1 s the FMU extrapolates its inputs at the step's start:
    # rising at 0.2 m/s, accelerating upward at 1 m/s², the ship is 0.2 + 0.5 = 0.7 m higher;
    # the sheave is that much above where the crane's joints (as the FMU reports them) put it.
    rising = QuadraticMotion(rate=[0, 0, -0.2, 0, 0, 0], acceleration=[0, 0, -1.0, 0, 0, 0])
    names = [*tip, "q.slew", "q.luff", "q.knuckle"]
    end = _vessel_run(fmu, rising, q0, v0, h=1.0, steps=1, out=names)[-1]
    local, _ = system.tip(end[3:])
    assert end[:3] == pytest.approx([local[0], local[1], local[2] + 0.7], abs=1e-12)


def test_an_existing_file_is_kept_without_force(fmu, capsys):
    before = fmu.read_bytes()
    assert main(["export-fmu", "--out", str(fmu)]) == 2
    assert "exists" in capsys.readouterr().err and fmu.read_bytes() == before


def test_the_reference_results_are_the_fmus(fmu):
    """The command writes the FMI cross-check's files beside the FMU from the native rollout;
    the FMU driven by `_in.csv` reproduces `_ref.csv` (measured 1.1e-14; the cross-check's
    RelTol is written as 1e-12)."""
    from fmpy.util import read_csv

    folder = fmu.parent
    ref = read_csv(str(folder / "bgcrane_crane_ref.csv"))
    inputs = read_csv(str(folder / "bgcrane_crane_in.csv"))
    lines = (folder / "bgcrane_crane_ref.opt").read_text().splitlines()
    opt = {k.strip(): float(v) for k, v in (line.split(",") for line in lines if line)}
    assert opt["StopTime"] == 10.0 and opt["StepSize"] == 1e-3
    res = simulate_fmu(
        str(fmu),
        stop_time=opt["StopTime"],
        output_interval=opt["StepSize"],
        input=inputs,
        output=list(ref.dtype.names[1:]),
    )
    assert len(res) == len(ref)
    for name in ref.dtype.names[1:]:
        scale = max(1.0, np.abs(ref[name]).max())
        assert np.max(np.abs(res[name] - ref[name])) <= opt["RelTol"] * scale, name


@pytest.fixture(scope="module")
def cosim_folder(fmu, tmp_path_factory):
    import shutil

    from validate.engines.cosim import write_system_structure
    from validate.engines.fmu_controller import export_controller_fmu

    folder = tmp_path_factory.mktemp("cosim")
    shutil.copy(fmu, folder / "crane.fmu")
    export_controller_fmu(folder / "hold.fmu")
    write_system_structure(folder)
    return folder


def test_the_controller_fmu_is_the_hold_controller(cosim_folder):
    """The controller FMU's C is HoldController (LiftController.effort) traced: its outputs
    at random joint states equal HoldController's to round-off (bound 1e-12 of the effort;
    the traced path differs from the float path only in tan's last bit)."""
    from validate.engines.cosim import _slave

    assert validate_fmu(str(cosim_folder / "hold.fmu")) == []
    import xml.etree.ElementTree as ET

    osp = ET.fromstring(
        zipfile.ZipFile(cosim_folder / "hold.fmu").read("extra/OspModelDescription.xml")
    )
    refs = {e.get("ref") for e in osp.iter() if e.tag.endswith("Variable")}
    md = read_model_description(str(cosim_folder / "hold.fmu"))
    assert refs == {v.name for v in md.modelVariables}  # every variable, and only those
    fmu, vr = _slave(cosim_folder / "hold.fmu", "controller")
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    rng = np.random.default_rng(0)
    ctrl = HoldController()
    for _ in range(10):
        q = np.concatenate([rng.uniform(-1, 1, 3), np.zeros(3)])
        v = np.concatenate([rng.normal(size=3), np.zeros(3)])
        names = [f"{k}.{n}" for k in ("q", "v") for n in ("slew", "luff", "knuckle")]
        fmu.setReal([vr[n] for n in names], [*q[:3], *v[:3]])
        efforts = ("slew_torque", "boom_cylinder_force", "jib_cylinder_force")
        got = np.array(fmu.getReal([vr[n] for n in efforts]))
        ref = ctrl(0.0, q, v)
        assert np.max(np.abs(got - ref)) <= 1e-12 * np.abs(ref).max()
    fmu.terminate()
    fmu.freeInstance()


def test_libcosim_runs_the_crane_with_its_controller_as_fmpy_does(cosim_folder):
    """The crane FMU and the controller FMU in libcosim from OspSystemStructure.xml (fixed
    step 1 ms, the ball thrown up 2 m/s), and the same system in fmpy in libcosim's
    fixed-step scheme: the trajectories are bitwise equal (the same binaries; the scheme as
    measured: Jacobi transfer, steps from libcosim's nanosecond clock). A Gauss-Seidel
    transfer differs by ~4e-3 m: the test can tell the schemes apart."""
    from validate.engines.cosim import run_fmpy, run_libcosim

    start = {"start.v.payload_z": 2.0}
    steps = 2000
    lib = run_libcosim(cosim_folder / "OspSystemStructure.xml", steps=steps, start=start)
    ref = run_fmpy(cosim_folder / "crane.fmu", cosim_folder / "hold.fmu", steps=steps,
                   start=start)  # fmt: skip
    assert np.array_equal(lib, ref)
    assert np.ptp(lib[:, 5]) > 0.1  # the ball moved
