"""Simulation scenarios, defined once for every engine: initial state, duration, controls."""

from __future__ import annotations

import hashlib
import math
import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import numpy as np

from bgcrane.control.lift import (
    HYDRAULIC_DT_S,
    HYDRAULIC_DURATION_S,
    HYDRAULIC_START,
    LIFT_START,
    HoldController,
    LiftController,
    TimeFunction,
    hydraulic_lift_commands,
    lift_plant,
)
from bgcrane.crane.system import CraneSystem
from bgcrane.errors import InputError
from bgcrane.hydraulics.kernel import resolve_backend, simulate
from bgcrane.hydraulics.plants import HydraulicCrane
from bgcrane.paths import data_path, package_dir, run_cache_dir
from bgcrane.rigid.chain_system import ChainSystem
from bgcrane.rigid.shipped import load
from bgcrane.sea.vessel import IrregularSea, Mount, RegularMotion
from bgcrane.sea.waves import RaoTable, load_rao_csv

__all__ = [
    "RUN_LOG_ENV",
    "SCENARIOS",
    "VESSEL_IRREGULAR",
    "VESSEL_SCENARIOS",
    "Scenario",
    "get_scenario",
    "hydraulic_lift_run",
    "hydraulic_plant",
    "on_vessel",
    "scenario_names",
    "vessel_irregular",
    "vessel_regular_motion",
]


@dataclass(frozen=True)
class Scenario:
    """One simulation, run identically by bgcrane and by MuJoCo.

    Attributes:
        name: identifier.
        model: shipped model (``'pendulum'``, ``'arm'``, ``'crane'``).
        payload: the crane with wire and ball payload (coordinates (θ, x, y, z)); else the bare
            chain.
        q0, v0: initial coordinates [rad, m] and rates, length n.
        duration_s: simulated time [s].
        damping_n_m_s: viscous damping of each joint [N m s/rad] (MuJoCo joint ``damping``).
        actuators: MJCF actuator names, in the order of the controller's output.
        controller: u = controller(t [s], q, v), a pure function of time and measured state,
            shape (len(actuators),) [N m or N]; None for an unactuated run.
        joint_limits: MuJoCo keeps its joint-limit constraints (the scenario stays inside).
        description: one sentence, with the seed figure it reproduces.
        vessel: the crane's root motion (``.at(t) -> BaseState``, e.g.
            :class:`bgcrane.sea.vessel.RegularMotion`), or None for fixed ground; with a vessel
            the payload centre in q is in world coordinates.
    """

    name: str
    model: str
    q0: tuple[float, ...]
    v0: tuple[float, ...]
    duration_s: float
    payload: bool = False
    damping_n_m_s: tuple[float, ...] | None = None
    actuators: tuple[str, ...] = ()
    controller: Callable[[float, np.ndarray, np.ndarray], np.ndarray] | None = None
    joint_limits: bool = False
    description: str = ""
    vessel: object | None = None

    @property
    def conservative(self) -> bool:
        """No damping, no actuation, no wire: the total energy must stay constant."""
        damped = self.damping_n_m_s is not None and any(d > 0 for d in self.damping_n_m_s)
        return not (damped or self.actuators or self.payload)

    def native_system(self, *, wire_semantics: str = "smooth_cable", dynamics: str = "closed_form"):
        """The bgcrane system that runs this scenario (a ChainSystem or a CraneSystem).

        Args:
            wire_semantics: the wire law, one of :data:`bgcrane.laws.wire.WIRE_LAWS`. The
                default, ``'smooth_cable'``, is the law the shipped MJCF's cable
                (``springlength="0 L"``) follows on MuJoCo >= 4.1; the harness passes the law
                it measured on the installed engine (``validate.engines.probes``).
            dynamics: ``'closed_form'`` or ``'model'``; see
            :data:`bgcrane.rigid.chain_system.DYNAMICS`.
        """
        model = load(self.model)
        if self.payload:
            return CraneSystem(
                model,
                wire_semantics=wire_semantics,
                dynamics=dynamics,
                damping_n_m_s=self.damping_n_m_s,
                vessel=self.vessel,
            )
        joints = [a.removesuffix("_motor") for a in self.actuators]
        return ChainSystem(
            model, damping_n_m_s=self.damping_n_m_s, actuated_joints=joints, dynamics=dynamics
        )


def _pendulum_torque(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Figures 8-9: a slow alternating push, 2 N m at 3 rad/s, near the 3.8 rad/s resonance."""
    return np.array([2.0 * math.sin(3.0 * t)])


# ------------------------------------------------------------------ the scenarios
#: The crane's mount on the supply vessel [m], in the ship frame (x forward, y port, z up,
#: from the reference point): 20 m aft, 6 m to port, on a 4.5 m high deck.
VESSEL_MOUNT_M = (-20.0, 6.0, 4.5)


def vessel_regular_motion():
    """The regular sea of ``vessel_regular``: heave 1.5 m at 8 s and roll 0.05 rad (2.9°) at
    7.5 s, a quarter period apart, the crane on :data:`VESSEL_MOUNT_M`."""

    return RegularMotion(
        amplitude=(0.0, 0.0, 1.5, 0.05, 0.0, 0.0),
        period_s=(0.0, 0.0, 8.0, 7.5, 0.0, 0.0),
        phase_rad=(0.0, 0.0, 0.0, math.pi / 2, 0.0, 0.0),
        mount=Mount(np.array(VESSEL_MOUNT_M)),
    )


def on_vessel(motion, q_root, v_root=None) -> tuple[np.ndarray, np.ndarray]:
    """A crane state given on the deck (joints, and the payload centre in the root frame at
    rest relative to it) as the state of a crane on the moving vessel at t = 0: the payload
    centre and its velocity in the world (moving with the deck point it sits at)."""
    base = motion.at(0.0)
    q, v = np.array(q_root, float), np.zeros(6) if v_root is None else np.array(v_root, float)
    r = base.rotation @ q[3:]
    q[3:] = base.position + r
    v[3:] = base.rotation @ v[3:] + base.linear_velocity + np.cross(base.angular_velocity, r)
    return q, v


def _vessel_scenarios() -> list[Scenario]:
    plant = lift_plant()
    motion = vessel_regular_motion()
    q0, v0 = on_vessel(motion, *plant.hanging_state(LIFT_START))
    return [
        Scenario(
            name="vessel_regular",
            model="crane",
            payload=True,
            q0=tuple(float(x) for x in q0),
            v0=tuple(float(x) for x in v0),
            duration_s=3.0,
            actuators=plant.actuator_names,
            controller=HoldController(),
            vessel=motion,
            description="The crane on the supply vessel in a regular sea (heave 1.5 m at 8 s, "
            "roll 2.9° at 7.5 s), holding the 20 t ball: the deck carries the crane, the ball "
            "swings and heaves on the wire.",
        ),
        vessel_irregular(**VESSEL_IRREGULAR),
    ]


#: The sea of the ``vessel_irregular`` scenario: JONSWAP Hs 2.5 m, Tp 8 s, beam seas, 10 min.
VESSEL_IRREGULAR = {"hs_m": 2.5, "tp_s": 8.0, "heading_deg": 90.0, "duration_s": 600.0}


def vessel_irregular(
    hs_m: float,
    tp_s: float,
    *,
    heading_deg: float = 90.0,
    duration_s: float,
    seed: int = 0,
    rao=None,
) -> Scenario:
    """The crane on the supply vessel in an irregular sea (``validate --sea HS TP``): JONSWAP
    through the MSS supply vessel's RAOs (:class:`bgcrane.sea.vessel.IrregularSea`), the crane on
    :data:`VESSEL_MOUNT_M` holding the 20 t ball.

    Args:
        rao: the vessel's RAOs: None (the MSS supply vessel's), a
            :class:`bgcrane.sea.waves.RaoTable` or a CSV path
            (:func:`bgcrane.sea.waves.load_rao_csv`; the mount is then not checked against the
            ship's size, which the file lacks).

    Raises:
        InputError: a sea state the RAO table cannot carry (see IrregularSea).
        ModelFileError: a malformed RAO file.
    """

    table = rao if (rao is None or isinstance(rao, RaoTable)) else load_rao_csv(rao)
    sea = IrregularSea(
        hs_m, tp_s, heading_deg, seed=seed, rao=table, mount=Mount(np.array(VESSEL_MOUNT_M))
    )
    plant = lift_plant()
    q0, v0 = on_vessel(sea, *plant.hanging_state(LIFT_START))
    return Scenario(
        name="vessel_irregular",
        model="crane",
        payload=True,
        q0=tuple(float(x) for x in q0),
        v0=tuple(float(x) for x in v0),
        duration_s=float(duration_s),
        actuators=plant.actuator_names,
        controller=HoldController(),
        vessel=sea,
        description=f"The crane on the supply vessel in an irregular sea (JONSWAP Hs "
        f"{hs_m:g} m, Tp {tp_s:g} s, heading {heading_deg:g}°, seed {seed}), holding the 20 t "
        "ball.",
    )


def hydraulic_plant():
    """The :class:`bgcrane.hydraulics.plants.HydraulicCrane` of ``crane_hydraulic_lift`` (physical
    wire law: the wire stays taut, where every law agrees)."""

    return HydraulicCrane(CraneSystem(wire_semantics="physical"))


def _inputs_digest() -> str:
    """SHA-256 of everything a run depends on: every source file of bgcrane, the shipped
    model files, and the numpy and scipy versions."""

    import scipy

    root = package_dir()
    h = hashlib.sha256(f"numpy {np.__version__} scipy {scipy.__version__}".encode())
    sources = [f for f in sorted(root.rglob("*.py")) if f.relative_to(root).parts[0] != "data"]
    named = [(f"bgcrane/{f.relative_to(root).as_posix()}", f) for f in sources]
    for rel in ("urdf/crane.urdf", "crane_equipment.toml", "crane_hydraulics.toml"):
        named.append((f"models/{rel}", data_path(*rel.split("/"))))
    for name, f in named:  # named as in the repository, wherever bgcrane is installed
        h.update(name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()


#: Environment variable naming a file to which every computation of a long run (not a cache
#: hit) appends one line, ``<run> <backend> <pid>``: how the tests count that one
#: ``validate`` run computes the hydraulic lift once, whatever its jobs.
RUN_LOG_ENV = "BGCRANE_RUN_LOG"


def _log_run(name: str, backend: str) -> None:

    path = os.environ.get(RUN_LOG_ENV)
    if path:
        with open(path, "a", encoding="utf-8") as f:
            f.write(f"{name} {backend} {os.getpid()}\n")


@cache
def hydraulic_lift_run(backend: str = "auto") -> dict[str, np.ndarray]:
    """The hydraulic run of ``crane_hydraulic_lift`` (rtol 1e-7), sampled every
    :data:`HYDRAULIC_DT_S`; see :func:`bgcrane.hydraulics.kernel.simulate` (``backend``:
    ``"compiled"``, Rodas4P on the traced kernel, about 0.15 s; ``"python"``, the reference,
    scipy's Radau, about a minute; ``"auto"``, compiled where a C compiler works).

    Computed once per process (``validate`` computes it before it starts its workers, which
    inherit it), and kept on disk (:func:`bgcrane.paths.run_cache_dir`) under the hash of every
    input (:func:`_inputs_digest`: a change to any bgcrane source or model file, or another numpy
    or scipy, computes it afresh) and of the backend."""

    backend = resolve_backend(backend)
    folder = run_cache_dir()
    digest = _inputs_digest()[:32]
    path = None if folder is None else folder / f"hydraulic_lift_{backend}_{digest}.npz"
    if path is not None and path.is_file():
        try:
            with np.load(path) as data:
                return {k: data[k] for k in data.files}
        except (OSError, ValueError):
            pass  # unreadable: compute it again
    _log_run("hydraulic_lift", backend)
    plant = hydraulic_plant()
    x0 = plant.holding_state(
        HYDRAULIC_START, supply_pa=plant.hydraulics.pump.compensator_pressure_pa
    )
    samples = round(HYDRAULIC_DURATION_S / HYDRAULIC_DT_S) + 1
    run = simulate(
        plant,
        x0,
        hydraulic_lift_commands,
        HYDRAULIC_DURATION_S,
        samples=samples,
        rtol=1e-7,
        backend=backend,
    )
    if path is not None:
        try:
            folder.mkdir(parents=True, exist_ok=True)
            # Written whole or not at all: another process never reads half a file.
            fd, tmp = tempfile.mkstemp(dir=folder, prefix=".run-", suffix=".npz")
            with os.fdopen(fd, "wb") as f:
                np.savez(f, **run)
            os.replace(tmp, path)
        except OSError:
            pass  # a read-only home: no cache
    return run


class RecordedEfforts:
    """The slew torque and cylinder forces the oil produced in :func:`hydraulic_lift_run`,
    played back (linear between the recorded samples): the mechanical side of the hydraulic
    lift, for any engine. A pure function of time."""

    def __call__(self, t: float, q, v) -> np.ndarray:
        run = hydraulic_lift_run()
        return np.array([np.interp(t, run["t"], col) for col in run["efforts"].T])

    def at_times(self, t) -> np.ndarray:
        """The efforts at each of the times t (m,) [s], shape (m, 3): the same interpolation
        as :meth:`__call__`, for all the times at once (a compiled rollout's steps)."""
        run = hydraulic_lift_run()
        t = np.asarray(t, float)
        return np.array([np.interp(t, run["t"], col) for col in run["efforts"].T]).T.reshape(
            len(t), -1
        )


def _crane_scenarios() -> list[Scenario]:
    plant = lift_plant()
    q_lift, v_lift = plant.hanging_state(LIFT_START)
    v_slack = v_lift.copy()
    v_slack[5] = 6.0  # the ball thrown up at 6 m/s: the wire goes slack for about 0.65 s
    hyd = hydraulic_plant()
    hyd_x0 = hyd.holding_state(HYDRAULIC_START)
    hyd_q0, hyd_v0 = hyd_x0[:6], hyd_x0[6:12]
    actuators = plant.actuator_names
    return [
        Scenario(
            name="crane_free",
            model="crane",
            q0=(0.0, -1.0, -0.5),
            v0=(0.25, 0.0, 0.3),
            duration_s=10.0,
            description="Unactuated, undamped crane swinging about its hanging pose while "
            "slewing (no wire, no payload, joint limits off).",
        ),
        Scenario(
            name="crane_lift",
            model="crane",
            payload=True,
            q0=tuple(q_lift),
            v0=tuple(v_lift),
            duration_s=16.0,
            actuators=actuators,
            controller=LiftController(),
            joint_limits=True,
            description="Figures 14-15: luff up, slew and lower with gravity-compensated PD "
            "on slew torque and cylinder forces; the ball swings on the wire.",
        ),
        Scenario(
            name="crane_hydraulic_lift",
            model="crane",
            payload=True,
            q0=tuple(hyd_q0),
            v0=tuple(hyd_v0),
            duration_s=HYDRAULIC_DURATION_S,
            actuators=actuators,
            controller=RecordedEfforts(),
            joint_limits=True,
            description="The crane moved by oil (bgcrane.hydraulics): the operator's valve "
            "commands lift, slew and lower the ball; the slew torque and cylinder forces the "
            "circuit produced drive both engines.",
        ),
        Scenario(
            name="crane_slack",
            model="crane",
            payload=True,
            q0=tuple(q_lift),
            v0=tuple(v_slack),
            duration_s=10.0,
            actuators=actuators,
            controller=HoldController(),
            joint_limits=True,
            description="The crane holds still while the ball, thrown up, slackens the wire "
            "and snaps it taut again.",
        ),
    ]


@cache
def _all() -> dict[str, Scenario]:
    items = [
        Scenario(
            name="pendulum_free",
            model="pendulum",
            q0=(math.pi / 3,),
            v0=(0.0,),
            duration_s=10.0,
            description="Figure 7, without friction: free swing from 60 degrees.",
        ),
        Scenario(
            name="pendulum_damped",
            model="pendulum",
            q0=(math.pi / 3,),
            v0=(0.0,),
            duration_s=10.0,
            damping_n_m_s=(0.5,),
            description="Figure 7, with joint friction modelled as viscous damping "
            "0.5 N m s/rad (damping ratio about 0.1).",
        ),
        Scenario(
            name="pendulum_torque",
            model="pendulum",
            q0=(0.0,),
            v0=(0.0,),
            duration_s=10.0,
            actuators=("hinge_motor",),
            controller=TimeFunction(_pendulum_torque),
            description="Figures 8-9: the hinge driven by a torque 2 sin(3 t) N m.",
        ),
        Scenario(
            name="arm_damped",
            model="arm",
            q0=(0.0, 0.0),
            v0=(0.0, 0.0),
            duration_s=10.0,
            damping_n_m_s=(2.0, 1.0),
            description="Figure 12: the arm released horizontal under gravity, damped joints.",
        ),
        *_crane_scenarios(),
        *_vessel_scenarios(),
    ]
    return {s.name: s for s in items}


def scenario_names() -> tuple[str, ...]:
    """Names of the defined scenarios."""
    return tuple(_all())


def get_scenario(name: str) -> Scenario:
    """The scenario called ``name``.

    Raises:
        InputError: unknown name.
    """
    try:
        return _all()[name]
    except KeyError:
        raise InputError("name", f"one of {scenario_names()}", name) from None


#: Scenario names (the scenarios are built on first use by :func:`get_scenario`).
SCENARIOS = (
    "pendulum_free",
    "pendulum_damped",
    "pendulum_torque",
    "arm_damped",
    "crane_free",
    "crane_lift",
    "crane_hydraulic_lift",
    "crane_slack",
)
#: The scenarios of a crane on a moving vessel (their own stage: validate.stages.vessel).
VESSEL_SCENARIOS = ("vessel_regular", "vessel_irregular")
