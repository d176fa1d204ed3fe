"""MuJoCo as a reference engine: load the shipped MJCF, read its geometry, run scenarios."""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

from bgcrane.errors import InputError, ModelFileError, NumericalError
from bgcrane.io.xmlfile import parse_xml_safely
from bgcrane.numerics.integrators import Trajectory, step_count
from bgcrane.paths import data_path

__all__ = [
    "INTEGRATORS",
    "MujocoSystem",
    "actuator_moment_dense",
    "check_cables",
    "load_model",
    "mjcf_path",
    "prepare_system",
    "simulate",
    "warning_counts",
]

#: Integrator names accepted by :func:`simulate`, and MuJoCo's enum member for each.
INTEGRATORS = {"rk4": "mjINT_RK4", "euler": "mjINT_EULER", "implicitfast": "mjINT_IMPLICITFAST"}
#: The shipped MJCF files, beside models/urdf (bgcrane's package data).
MJCF_DIR = data_path("mjcf")
#: Name of the payload body and its free joint in models/mjcf/crane.xml.
PAYLOAD_BODY = "payload"
#: Largest payload angular velocity accepted as round-off [rad/s]: the wire acts through the
#: ball's centre, so MuJoCo's moment arm is zero up to round-off (seen: 1e-30 rad/s).
PAYLOAD_SPIN_TOL_RAD_S = 1e-9


def mjcf_path(name: str | os.PathLike) -> Path:
    """The MJCF file of a shipped model name (``'pendulum'``, ``'arm'``, ``'crane'``) or a path."""
    text = str(name)
    if text in ("pendulum", "arm", "crane"):
        return MJCF_DIR / f"{text}.xml"
    return Path(text)


def load_model(name: str | os.PathLike, *, without_payload: bool = False):
    """Compile a shipped or given MJCF file.

    Args:
        name: shipped model name or MJCF path.
        without_payload: drop the ``payload`` body, the ``wire`` tendon and the keyframes (which
            hold the payload's coordinates), leaving the bare three-joint crane of the URDF.

    Returns:
        ``mujoco.MjModel``.

    Raises:
        ModelFileError: the file is missing, fails :func:`bgcrane.io.xmlfile.parse_xml_safely`
            (DOCTYPE, ``<include>``, a file outside the model's directory, NaN/Inf), MuJoCo
            rejects it or warns while compiling it, or it has a damped cable without
            stiffness (:func:`check_cables`).
    """

    path = mjcf_path(name)
    # Before MuJoCo reads it: no DOCTYPE/entities, no <include>, no file outside the model's
    # directory, no NaN/Inf (MuJoCo would follow the files and compile NaN). A URDF (MuJoCo
    # compiles those too: validate.engines.urdf_mujoco.derive writes one) may name no file at all.
    root, _ = parse_xml_safely(path, kind="URDF")
    if root.tag == "robot":
        named = [el for el in root.iter() if isinstance(el.tag, str) and el.get("filename")]
        if named:
            raise ModelFileError(
                path,
                "a URDF for MuJoCo must name no file (MuJoCo would read it); give no --mjcf "
                "and validate derives a copy without meshes",
                element=f"<{named[0].tag}>",
                value=named[0].get("filename"),
            )
    else:
        parse_xml_safely(path, kind="MJCF")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
        if without_payload:
            body = spec.body(PAYLOAD_BODY)
            if body is None:
                raise ModelFileError(path, "no payload body to remove", element=PAYLOAD_BODY)
            for tendon in list(spec.tendons):
                if tendon.name == "wire":
                    spec.delete(tendon)
            spec.delete(body)
            for key in list(spec.keys):
                spec.delete(key)
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")
            model = spec.compile()
    except ValueError as exc:  # MuJoCo's parse and compile errors, on one line
        text = " ".join(str(exc).split())
        raise ModelFileError(path, f"MuJoCo cannot compile the model: {text}") from None
    # Our own, version-independent check first (it names the tendon and the numbers), then
    # any warning of MuJoCo's compiler: a model the engine warns about is not compared.
    check_cables(model, path)
    if seen:
        text = " ".join(str(seen[0].message).split())
        raise ModelFileError(path, f"MuJoCo warns when compiling the model: {text}")
    return model


def check_cables(model, path: str | os.PathLike) -> None:
    """Refuse a cable (a spatial tendon with springlength "0 L", L > 0) that has damping but
    no stiffness: MuJoCo >= 4.1 applies no force at all to it (and warns at compile time),
    MuJoCo < 4.1 a damper force whether slack or not, so the model means different machines
    on different engines.

    Args:
        model: a compiled ``mujoco.MjModel``.
        path: the MJCF file, for the message.

    Raises:
        ModelFileError: naming the tendon and its stiffness and damping.
    """

    for i in range(model.ntendon):
        lower, upper = (float(x) for x in model.tendon_lengthspring[i])
        # A fixed tendon's path is joints (mjWRAP_JOINT); a spatial one's starts at a site.
        first = int(model.tendon_adr[i])
        spatial = int(model.tendon_num[i]) > 0 and int(model.wrap_type[first]) != int(
            mujoco.mjtWrap.mjWRAP_JOINT
        )
        k, c = float(model.tendon_stiffness[i]), float(model.tendon_damping[i])
        if spatial and lower == 0.0 and upper > 0.0 and k == 0.0 and c > 0.0:
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_TENDON, i) or f"#{i}"
            raise ModelFileError(
                path,
                "a cable (springlength '0 L') with damping but zero stiffness: MuJoCo >= 4.1 "
                "applies no force to it, older MuJoCo a damper force even when slack; give it "
                "a stiffness or move the damping to a joint",
                element=f"tendon '{name}'",
                value=f"stiffness 0, damping {c:g}",
            )


def actuator_moment_dense(model, data) -> np.ndarray:
    """Actuator moment arms expanded from MuJoCo's sparse storage.

    Needs ``mj_forward`` (or ``mj_fwdActuation``'s predecessors) to have run on ``data``.

    Returns:
        ``moment[i, j] = d(length of actuator i)/d(qvel j)``, shape (nu, nv).
    """
    out = np.zeros((model.nu, model.nv))
    for i in range(model.nu):
        adr, nnz = int(data.moment_rowadr[i]), int(data.moment_rownnz[i])
        cols = data.moment_colind[adr : adr + nnz]
        out[i, cols] = data.actuator_moment[adr : adr + nnz]
    return out


def warning_counts(data) -> dict[str, int]:
    """MuJoCo's warning counters by name (``mjWARN_*`` without the prefix), only those > 0."""

    if not data.warning.number.any():  # the per-step fast path (~2 us instead of ~10 us)
        return {}
    out = {}
    for name, member in mujoco.mjtWarning.__members__.items():
        if name == "mjNWARNING":
            continue
        n = int(data.warning[int(member)].number)
        if n:
            out[name.removeprefix("mjWARN_")] = n
    return out


@dataclass
class MujocoSystem:
    """A compiled MJCF model with the map between MuJoCo's state and bgcrane's coordinates.

    bgcrane's coordinates are the hinge angles in MJCF joint order, then, if the model has a
    free-floating payload, its centre's world position (x, y, z). MuJoCo's free joint also has
    three rotational dofs: the wire acts through the ball's centre, so nothing turns the ball and
    they keep zero velocity up to round-off (checked by :meth:`get_state`).

    Attributes:
        model: ``mujoco.MjModel``.
        data: ``mujoco.MjData``.
        coordinate_names: names of bgcrane's coordinates, length n.
        qpos_index: MuJoCo qpos index of each coordinate, shape (n,).
        dof_index: MuJoCo qvel index of each coordinate, shape (n,).
    """

    model: object
    data: object
    coordinate_names: tuple[str, ...] = ()
    qpos_index: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    dof_index: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    free_joint: int = -1

    @classmethod
    def from_model(cls, model) -> MujocoSystem:
        """Build the coordinate map of a compiled model (hinges and at most one free joint)."""

        names, qidx, didx, free = [], [], [], -1
        for j in range(model.njnt):
            jtype = int(model.jnt_type[j])
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
            if jtype in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
                names.append(name)
                qidx.append(int(model.jnt_qposadr[j]))
                didx.append(int(model.jnt_dofadr[j]))
            elif jtype == int(mujoco.mjtJoint.mjJNT_FREE) and free < 0:
                free = j
            else:
                raise ModelFileError(
                    "<compiled MJCF>",
                    "only hinge and slide joints and one free joint are supported",
                    element=f"joint '{name}'",
                    value=jtype,
                )
        if free >= 0:
            qa, da = int(model.jnt_qposadr[free]), int(model.jnt_dofadr[free])
            names += ["payload_x", "payload_y", "payload_z"]
            qidx += [qa, qa + 1, qa + 2]
            didx += [da, da + 1, da + 2]
        return cls(
            model=model,
            data=mujoco.MjData(model),
            coordinate_names=tuple(names),
            qpos_index=np.array(qidx, int),
            dof_index=np.array(didx, int),
            free_joint=free,
        )

    @property
    def n(self) -> int:
        """Number of bgcrane coordinates."""
        return len(self.coordinate_names)

    def set_state(self, q: np.ndarray, v: np.ndarray, *, time_s: float = 0.0) -> None:
        """Write bgcrane's (q, v), shapes (n,), into MuJoCo's state (payload unrotated, at rest
        in rotation), and run ``mj_forward``."""

        m, d = self.model, self.data
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        if q.shape != (self.n,) or v.shape != (self.n,):
            raise InputError("q, v", f"shape ({self.n},)", (q.shape, v.shape))
        d.qpos[:] = m.qpos0
        d.qvel[:] = 0.0
        d.act[:] = 0.0
        d.qpos[self.qpos_index] = q
        d.qvel[self.dof_index] = v
        if self.free_joint >= 0:
            qa = int(m.jnt_qposadr[self.free_joint])
            d.qpos[qa + 3 : qa + 7] = (1.0, 0.0, 0.0, 0.0)
        d.time = time_s
        mujoco.mj_forward(m, d)

    def get_state(self) -> tuple[np.ndarray, np.ndarray]:
        """bgcrane's (q, v), shapes (n,), from MuJoCo's state.

        Raises:
            NumericalError: the payload's angular velocity exceeds
                :data:`PAYLOAD_SPIN_TOL_RAD_S` (only round-off, ~1e-30 rad/s, is expected: the
                wire acts through the ball's centre).
        """
        d = self.data
        if self.free_joint >= 0:
            da = int(self.model.jnt_dofadr[self.free_joint])
            w = d.qvel[da + 3 : da + 6]
            if np.any(np.abs(w) > PAYLOAD_SPIN_TOL_RAD_S):
                raise NumericalError(
                    "the payload started to spin", time_s=float(d.time), state=w.copy()
                )
        return d.qpos[self.qpos_index].copy(), d.qvel[self.dof_index].copy()

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """MuJoCo's joint-space inertia ``mj_fullM`` restricted to bgcrane's coordinates.

        Args:
            q: coordinates, shape (n,).

        Returns:
            M [kg m^2, kg m, kg], shape (n, n).
        """

        self.set_state(q, np.zeros(self.n))
        full = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, self.data, full)
        return full[np.ix_(self.dof_index, self.dof_index)]

    def actuator_moments(self, q: np.ndarray) -> np.ndarray:
        """Actuator moment arms on bgcrane's coordinates, shape (nu, n) [m or 1]."""
        self.set_state(q, np.zeros(self.n))
        return actuator_moment_dense(self.model, self.data)[:, self.dof_index]

    def actuator_lengths(self) -> np.ndarray:
        """Current actuator lengths (joint angle or cylinder length), shape (nu,) [rad or m]."""
        return self.data.actuator_length.copy()

    def actuator_ids(self, names: Sequence[str]) -> np.ndarray:
        """MuJoCo actuator indices of the given actuator names, shape (len(names),)."""

        ids = []
        for name in names:
            i = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            if i < 0:
                raise InputError("actuators", "names of actuators in the MJCF", name)
            ids.append(i)
        return np.array(ids, int)

    def force_parts(
        self, q: np.ndarray, v: np.ndarray, ctrl: dict[int, float] | None = None
    ) -> dict[str, np.ndarray]:
        """MuJoCo's generalized forces by origin at a state, on bgcrane's coordinates, each
        shape (n,): M q̈ = actuators + wire + damping + constraints − gravity − bias.

        After ``mj_forward``: ``actuators`` qfrc_actuator; ``damping`` −dof_damping ⊙ qvel
        (MuJoCo's joint damper); ``wire`` the rest of qfrc_passive (tendon spring and damper);
        ``constraints`` qfrc_constraint; ``gravity`` qfrc_bias at zero velocity (a second
        ``MjData``); ``bias`` qfrc_bias less gravity (Coriolis and centrifugal).

        Args:
            q, v: bgcrane's coordinates and rates, shapes (n,).
            ctrl: actuator index → control value; the others are zero.
        """

        m, d = self.model, self.data
        d.ctrl[:] = 0.0
        for i, value in (ctrl or {}).items():
            d.ctrl[i] = value
        self.set_state(q, v)
        idx = self.dof_index
        damping = -m.dof_damping * d.qvel
        parts = {
            "actuators": d.qfrc_actuator[idx].copy(),
            "wire": (d.qfrc_passive - damping)[idx],
            "damping": damping[idx],
            "constraints": d.qfrc_constraint[idx].copy(),
        }
        rest = mujoco.MjData(m)
        rest.qpos[:] = d.qpos
        mujoco.mj_forward(m, rest)
        parts["gravity"] = rest.qfrc_bias[idx].copy()
        parts["bias"] = (d.qfrc_bias - rest.qfrc_bias)[idx]
        return parts

    def energies(self) -> dict[str, float]:
        """Energies of the current state, computed after ``mj_forward`` from MuJoCo's quantities.

        ``kinetic`` is ½ vᵀ M v (``mj_mulM``); ``gravity`` is −Σ m_b g·c_b over the bodies
        that move (static bodies such as the pedestal are left out, as Pinocchio merges them
        into the fixed base), ``tendon`` the spring energy of the tendons with their dead band.
        ``mujoco_total`` is MuJoCo's own ``data.energy`` sum (with the static bodies' constant).

        Returns:
            dict of floats [J].
        """

        mujoco.mj_forward(self.model, self.data)
        rec = _Recorder(self, 1)
        rec.store(0)
        return {key: float(value[0]) for key, value in rec.energies().items()}


class _Recorder:
    """MuJoCo quantities of ``count`` states, stored one by one after ``mj_forward`` (a few
    copies each), and the energies computed from them all at once (numpy over the batch)."""

    def __init__(self, sys: MujocoSystem, count: int):
        m = sys.model
        self.sys = sys
        self.qvel = np.zeros((count, m.nv))
        self.mv = np.zeros((count, m.nv))  # M(q) v
        self.xipos = np.zeros((count, m.nbody, 3))
        self.ten_length = np.zeros((count, m.ntendon))
        self.ten_velocity = np.zeros((count, m.ntendon))
        self.damper = np.zeros((count, m.nv))  # qfrc_damper
        self.actuator_length = np.zeros((count, m.nu))
        self.energy = np.zeros((count, 2))

    def store(self, k: int) -> None:
        """Keep the current (forwarded) state's quantities as state ``k``."""

        m, d = self.sys.model, self.sys.data
        self.qvel[k] = d.qvel
        mujoco.mj_mulM(m, d, self.mv[k], d.qvel)
        self.xipos[k] = d.xipos
        self.ten_length[k] = d.ten_length
        self.ten_velocity[k] = d.ten_velocity
        self.damper[k] = d.qfrc_damper
        self.actuator_length[k] = d.actuator_length
        self.energy[k] = d.energy

    def energies(self) -> dict[str, np.ndarray]:
        """:meth:`MujocoSystem.energies` of every stored state, arrays (count,) [J]."""
        m = self.sys.model
        kinetic = 0.5 * np.einsum("ki,ki->k", self.qvel, self.mv)
        moving = m.body_weldid != 0
        weight = m.body_mass[moving, None] * m.opt.gravity  # (moving bodies, 3) [N]
        gravity = -np.einsum("kbj,bj->k", self.xipos[:, moving], weight)
        tendon = np.zeros(len(kinetic))
        for t in range(m.ntendon):
            k = float(m.tendon_stiffness[t])
            if k == 0.0:
                continue
            lo, hi = m.tendon_lengthspring[t]
            length = self.ten_length[:, t]
            stretch = np.where(length > hi, length - hi, np.where(length < lo, length - lo, 0.0))
            tendon += 0.5 * k * stretch * stretch
        return {
            "kinetic": kinetic,
            "gravity": gravity,
            "tendon": tendon,
            "total": kinetic + gravity + tendon,
            "mujoco_total": self.energy[:, 0] + self.energy[:, 1],
        }


def _rollout_in_c(sys: MujocoSystem, steps: int, qpos: np.ndarray, qvel: np.ndarray) -> bool:
    """Step the current state ``steps`` times with ``mujoco.rollout`` (no control), writing
    the states into qpos (steps+1, nq) and qvel (steps+1, nv); True if every state is finite,
    the payload does not spin and MuJoCo raised no warning. False leaves ``sys.data`` at the
    initial state, for the step-by-step loop to redo the run and report where it failed."""

    m, d = sys.model, sys.data
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    init = np.zeros(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, init, spec)
    qpos[0], qvel[0] = d.qpos, d.qvel
    before = d.warning.number.copy()
    hist, _ = rollout.rollout(m, d, init[None], nstep=steps)
    hist = hist[0]
    ok = bool(np.all(np.isfinite(hist))) and np.array_equal(d.warning.number, before)
    if ok and sys.free_joint >= 0:
        da = int(m.jnt_dofadr[sys.free_joint])
        ok = not np.any(
            np.abs(hist[:, 1 + m.nq + da + 3 : 1 + m.nq + da + 6]) > PAYLOAD_SPIN_TOL_RAD_S
        )
    # The full-physics state is (time, qpos, qvel, act, ...); hist holds the states after
    # each step.
    qpos[1:] = hist[:, 1 : 1 + m.nq]
    qvel[1:] = hist[:, 1 + m.nq : 1 + m.nq + m.nv]
    mujoco.mj_setState(m, d, hist[-1] if ok else init, spec)
    if not ok:
        mujoco.mj_forward(m, d)
    return ok


def prepare_system(
    model_name: str,
    *,
    dt: float,
    integrator: str = "rk4",
    damping_n_m_s: Sequence[float] | None = None,
    joint_limits: bool = False,
    without_payload: bool = False,
) -> MujocoSystem:
    """The compiled model set up as :func:`simulate` runs it (step, integrator, joint
    damping, limits on or off, payload or not); arguments as there.

    Raises:
        InputError: an unknown integrator, a bad dt, a damping of the wrong shape.
        ModelFileError: see :func:`load_model`.
    """

    if integrator not in INTEGRATORS:
        raise InputError("integrator", f"one of {sorted(INTEGRATORS)}", integrator)
    if not (dt > 0.0 and np.isfinite(dt)):
        raise InputError("dt", "a positive time step [s]", dt)
    model = load_model(model_name, without_payload=without_payload)
    model.opt.timestep = dt
    model.opt.integrator = int(getattr(mujoco.mjtIntegrator, INTEGRATORS[integrator]))
    if not joint_limits:
        model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_LIMIT)
    sys = MujocoSystem.from_model(model)
    hinge_dofs = sys.dof_index[: sys.n - (3 if sys.free_joint >= 0 else 0)]
    if damping_n_m_s is not None:
        damping = np.asarray(damping_n_m_s, dtype=float)
        if damping.shape != hinge_dofs.shape:
            raise InputError("damping_n_m_s", f"shape {hinge_dofs.shape}", damping.shape)
        model.dof_damping[hinge_dofs] = damping
    return sys


def simulate(
    model_name: str,
    q0: np.ndarray,
    v0: np.ndarray,
    *,
    dt_s: float,
    duration_s: float,
    integrator: str = "rk4",
    controller: Callable[[float, np.ndarray, np.ndarray], np.ndarray] | None = None,
    actuators: Sequence[str] = (),
    damping_n_m_s: Sequence[float] | None = None,
    joint_limits: bool = False,
    without_payload: bool = False,
) -> Trajectory:
    """Run one scenario in MuJoCo with controls held constant over each step.

    At step k the controller sees (t_k, q_k, v_k) in bgcrane's coordinates, its output is written
    to ``ctrl`` and ``mj_step`` advances one step of ``dt_s``. Energies are computed afterwards,
    state by state, after ``mj_forward`` (``mjData.energy`` after ``mj_step`` belongs to an
    earlier stage of the step).

    Args:
        model_name: shipped MJCF model name or path.
        q0, v0: initial coordinates and velocities, shapes (n,).
        dt_s: time step [s].
        duration_s: simulated time [s], a whole number of steps:
            :func:`bgcrane.numerics.integrators.step_count` (duration_s, dt_s) of them.
        integrator: a key of :data:`INTEGRATORS`.
        controller: u = controller(t, q, v), shape (len(actuators),) [N m or N]; None: no input.
        actuators: MJCF actuator names, in the controller's output order.
        damping_n_m_s: viscous damping of each hinge [N m s/rad], shape (number of hinges,);
            None keeps the MJCF's (zero).
        joint_limits: keep MuJoCo's joint-limit constraints (the native model has none; a
            scenario that keeps them must stay inside the limits, and ``limit_active`` says
            whether it did).
        without_payload: see :func:`load_model`.

    Returns:
        :class:`bgcrane.numerics.integrators.Trajectory` with ``t_s`` (steps+1,), ``q``,
        ``v`` (steps+1, n), ``u`` (steps, nu), actuator ``lengths`` (steps+1, nu), ``energy``
        (name → (steps+1,) arrays), ``tendon_length`` and ``tendon_velocity`` (steps+1,
        ntendon), ``dissipation_w`` (steps+1,) the power −qfrc_damperᵀ qvel lost in joint and
        tendon dampers [W], ``warnings`` (name → count), ``limit_active`` (bool), ``wall_s``
        (float), ``backend`` ``"mujoco"``, ``coordinate_names``.

    Raises:
        InputError: an unknown integrator, a bad step, duration (not a whole number of
            steps) or shape.
        NumericalError: the state became NaN or Inf, or MuJoCo raised a warning mid-run.
    """

    steps = step_count(duration_s, dt_s)
    dt = dt_s
    sys = prepare_system(
        model_name,
        dt=dt,
        integrator=integrator,
        damping_n_m_s=damping_n_m_s,
        joint_limits=joint_limits,
        without_payload=without_payload,
    )
    ids = sys.actuator_ids(actuators)
    m, d = sys.model, sys.data
    sys.set_state(np.asarray(q0, float), np.asarray(v0, float))
    n, nu = sys.n, len(ids)
    t = np.arange(steps + 1) * dt
    qs = np.zeros((steps + 1, n))
    vs = np.zeros((steps + 1, n))
    us = np.zeros((steps, nu))
    qpos = np.zeros((steps + 1, m.nq))
    qvel = np.zeros((steps + 1, m.nv))
    limit_active = False
    start = time.perf_counter()
    if nu == 0 and not joint_limits and steps > 0 and _rollout_in_c(sys, steps, qpos, qvel):
        # Nothing to compute between steps: MuJoCo's own loop (mujoco.rollout, the same
        # mj_step on the same data) stepped it, and the checks run on the history after.
        qs[:] = qpos[:, sys.qpos_index]
        vs[:] = qvel[:, sys.dof_index]
        steps_done = steps + 1
    else:
        steps_done = 0
    for k in range(steps_done, steps + 1):
        q, v = sys.get_state()
        qs[k], vs[k] = q, v
        qpos[k], qvel[k] = d.qpos, d.qvel
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise NumericalError("MuJoCo state is not finite", time_s=float(d.time), state=q)
        if k == steps:
            break
        if nu:
            u = np.asarray(controller(float(t[k]), q, v), dtype=float)
            us[k] = u
            d.ctrl[:] = 0.0
            d.ctrl[ids] = u
        mujoco.mj_step(m, d)
        limit_active |= d.nefc > 0
        if warning_counts(d):
            # The state MuJoCo warned at, in bgcrane's coordinates (as a diverging native
            # run reports its own), so that the failure says where it went wrong.
            q_bad, v_bad = sys.get_state()
            raise NumericalError(
                f"MuJoCo warning {warning_counts(d)}",
                time_s=float(d.time),
                state=np.concatenate([q_bad, v_bad]),
            )
    wall = time.perf_counter() - start
    # Energies, actuator and tendon lengths of every stored state, each after mj_forward.
    rec = _Recorder(sys, steps + 1)
    for k in range(steps + 1):
        d.qpos[:], d.qvel[:] = qpos[k], qvel[k]
        mujoco.mj_forward(m, d)
        rec.store(k)
        limit_active |= d.nefc > 0  # (what the stepping loop sees too; mujoco.rollout does not)
    energy = rec.energies()
    dissipation = -np.einsum("ki,ki->k", rec.damper, rec.qvel)
    lengths = rec.actuator_length[:, ids]
    ten_len, ten_vel = rec.ten_length, rec.ten_velocity
    return Trajectory(
        t,
        qs,
        vs,
        us,
        wall_s=wall,
        backend="mujoco",
        energy=energy,
        dissipation_w=dissipation,
        lengths=lengths,
        tendon_length=ten_len,
        tendon_velocity=ten_vel,
        warnings=warning_counts(d),
        limit_active=bool(limit_active),
        coordinate_names=tuple(sys.coordinate_names),
    )
