"""MuJoCo's crane on a moving vessel, with the vessel's motion prescribed exactly.

MuJoCo has no exact prescribed motion (a mocap body with a weld, or joint equalities, are
soft constraints with their own compliance). So the harness drives the stages itself: the
shipped crane MJCF with its pedestal on a free joint ``vessel_free``; at each stage the
vessel's pose and velocity are written into that joint, ``mj_forward`` computes MuJoCo's mass
matrix and smooth forces (bias, passive: the wire; actuators), and the crane's joints and
the payload follow from the partitioned equations M_ff a_f = f_f − M_fb a_b with the vessel's
acceleration a_b prescribed. The same fixed-step integrator as the native side advances both,
so the two agree to round-off: what is compared is every force and inertia MuJoCo computes on
a moving base, stage by stage.

MuJoCo's free joint: qpos = (position, quaternion w x y z), qvel = (linear velocity in the
world, angular velocity in the body's local frame), qacc their time derivatives, (p̈, Rᵀ ω̇).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from bgcrane.errors import InputError
from bgcrane.rigid.root_motion import BaseState
from bgcrane.sea.vessel import motion_states

from .mujoco_backend import load_model, mjcf_path

__all__ = ["VESSEL_JOINT", "WINCH_JOINT", "VesselRig", "load_vessel_model"]

#: The free joint the harness adds to the pedestal.
VESSEL_JOINT = "vessel_free"


#: The winch's slide joint the harness adds inside the jib (with ``winch=True``).
WINCH_JOINT = "winch_slide"
#: Distance from the sheave to the winch carriage's site at zero slide [m].
WINCH_REACH_M = 1.0
#: The carriage's mass [kg] and principal inertias [kg m²]: MuJoCo needs a moving body to
#: have some; its motion is prescribed, and at this size its inertia is below round-off
#: next to the crane's (1e-12 against ~1e4).
WINCH_CARRIAGE_MASS = 1e-12


def load_vessel_model(name: str = "crane", *, winch: bool = False):
    """The crane MJCF with its pedestal on the free joint :data:`VESSEL_JOINT` (keyframes
    dropped: their qpos no longer fits), after :func:`validate.engines.mujoco_backend.load_model`'s
    checks of the file.

    With ``winch``, the wire runs on from the sheave along the jib's axis into the jib, to a
    site on a massless carriage on the slide joint :data:`WINCH_JOINT` (axis −x of the jib,
    :data:`WINCH_REACH_M` from the sheave at zero slide), and its spring length grows by that
    reach. The slide s = l₀ − L₀ (l₀ the MJCF's spring length, L₀ the paid-out length), so
    that the tendon's length minus its spring length is the wire's l − L₀ and its velocity
    the stretch rate l̇ − L̇₀: MuJoCo's own spring, damper or cable law acts on the paid-out
    wire. The two segments' pulls on the jib (at the sheave and at the carriage) lie on one
    line and cancel; the payload side's pull on the sheave remains.

    Returns:
        ``mujoco.MjModel``.
    """

    load_model(name)  # the file's checks (untrusted input, cables, warnings)
    spec = mujoco.MjSpec.from_file(str(mjcf_path(name)))
    joint = spec.body("pedestal").add_freejoint()
    joint.name = VESSEL_JOINT
    for key in list(spec.keys):
        spec.delete(key)
    if winch:
        wire = spec.tendon("wire")
        tip = spec.site("jib_tip")
        body = tip.parent
        pos = np.asarray(tip.pos, float)
        car = body.add_body(
            name="winch_carriage",
            pos=pos - np.array([WINCH_REACH_M, 0.0, 0.0]),
            mass=WINCH_CARRIAGE_MASS,
            inertia=[WINCH_CARRIAGE_MASS] * 3,
            explicitinertial=True,
        )
        car.add_joint(name=WINCH_JOINT, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[-1.0, 0.0, 0.0])
        car.add_site(name="winch_drum")
        spring = np.array(wire.springlength, float)
        props = dict(
            stiffness=wire.stiffness, damping=wire.damping, width=wire.width
        )  # fmt: skip
        spec.delete(wire)
        new = spec.add_tendon(name="wire", springlength=[spring[0], spring[1] + WINCH_REACH_M])
        for key, value in props.items():
            setattr(new, key, value)
        for site in ("winch_drum", "jib_tip", "payload_hook"):
            new.wrap_site(site)
    return spec.compile()


def _libm(fn):
    """``fn`` (a ``math`` function) elementwise on an array: the C library's value at every
    element, as on a float (numpy's own loops may differ from it in the last bit)."""

    def apply(x):
        x = np.asarray(x, float)
        return np.fromiter(map(fn, x.ravel().tolist()), float, x.size).reshape(x.shape)

    return apply


class VesselRig:
    """MuJoCo's crane with wire and payload on a prescribed vessel motion, as a system for
    :func:`bgcrane.numerics.integrators.integrate` (``time_dependent``: its accelerations depend on
    t).

    Coordinates as :class:`bgcrane.crane.system.CraneSystem`: q = (slew, luff, knuckle,
    payload centre in the world), n = 6, nu = 3 (slew torque, cylinder forces).

    Args:
        vessel: the root's motion, ``.at(t) -> BaseState`` (the pedestal frame).
        damping_n_m_s: joint damping of the three hinges [N m s/rad], or None (the MJCF's).
        actuators: the MJCF actuator names, in the order of u.
    """

    n = 6
    nu = 3
    time_dependent = True

    def __init__(self, vessel, *, damping_n_m_s=None, actuators=(), winch: bool = False):

        self._mj = mujoco
        m = load_vessel_model("crane", winch=winch)
        self.winch = bool(winch)
        if winch:
            # q[6] = L₀ (paid out), u[3] = L̈₀: the slide s = l₀ − L₀ (load_vessel_model).
            self.n, self.nu = 7, 4
            wid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, "wire")
            self._rest0 = float(m.tendon_lengthspring[wid, 1]) - WINCH_REACH_M
            sj = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, WINCH_JOINT)
            self._slide_q, self._slide_v = int(m.jnt_qposadr[sj]), int(m.jnt_dofadr[sj])
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_LIMIT)
        self.model, self.data = m, mujoco.MjData(m)
        self.vessel = vessel
        jid = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j): j for j in range(m.njnt)}
        self._base_q = int(m.jnt_qposadr[jid[VESSEL_JOINT]])
        self._base_v = int(m.jnt_dofadr[jid[VESSEL_JOINT]])
        self._pay_q = int(m.jnt_qposadr[jid["payload_free"]])
        self._pay_v = int(m.jnt_dofadr[jid["payload_free"]])
        hinges = ("slew", "luff", "knuckle")
        self._hq = np.array([m.jnt_qposadr[jid[h]] for h in hinges], int)
        self._hv = np.array([m.jnt_dofadr[jid[h]] for h in hinges], int)
        if damping_n_m_s is not None:
            m.dof_damping[self._hv] = np.asarray(damping_n_m_s, float)
        # Free dofs: the hinges and the payload's six; prescribed: the vessel's six.
        self._free = np.concatenate([self._hv, np.arange(self._pay_v, self._pay_v + 6)])
        self._base = np.arange(self._base_v, self._base_v + 6)
        if winch:
            self._base = np.append(self._base, self._slide_v)
        ids = []
        for name in actuators:
            i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            if i < 0:
                raise InputError("actuators", "names of actuators in the MJCF", name)
            ids.append(i)
        self._act = np.array(ids, int)
        self._full = np.zeros((m.nv, m.nv))
        self._ff = np.ix_(self._free, self._free)
        self._fb = np.ix_(self._free, self._base)
        self._prepared: dict[float, tuple] = {}  # stage time -> base coordinates (prepare)
        # What _set writes: the vessel's qpos (7) and qvel (6), the hinges', the payload
        # centre's (3 each), with the winch the slide's.
        base_q = range(self._base_q, self._base_q + 7)
        base_v = range(self._base_v, self._base_v + 6)
        self._set_q = np.array([*base_q, *self._hq, *range(self._pay_q, self._pay_q + 3)])
        self._set_v = np.array([*base_v, *self._hv, *range(self._pay_v, self._pay_v + 3)])
        if winch:
            self._set_q = np.append(self._set_q, self._slide_q)
            self._set_v = np.append(self._set_v, self._slide_v)
        self._qpos_rest = np.array(m.qpos0)
        self._qpos_rest[self._pay_q + 3 : self._pay_q + 7] = (1.0, 0.0, 0.0, 0.0)

    def _base_coords(self, base) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The free joint's qpos (7), qvel (6) and qacc (6) for the root's state ``base``
        (MuJoCo's conventions, see the module)."""
        quat = np.empty(4)
        self._mj.mju_mat2Quat(quat, np.ascontiguousarray(base.rotation).ravel())
        rt = base.rotation.T
        qpos = np.concatenate([base.position, quat])
        qvel = np.concatenate([base.linear_velocity, rt @ base.angular_velocity])
        qacc = np.concatenate([base.linear_acceleration, rt @ base.angular_acceleration])
        return qpos, qvel, qacc

    def prepare(self, dt: float, duration_s: float) -> int:
        """Evaluate the vessel's motion at once at every stage time an RK4 run of this rig
        from t = 0 asks for (:func:`bgcrane.numerics.integrators.integrate` with ``dt`` and
        ``duration_s``: t_k = k h, t_k + h/2 and t_k + h, formed as
        :func:`bgcrane.numerics.integrators.rk4_step` forms them), so that a stage reads its base
        coordinates from a table instead of evaluating the motion in Python (~50 us each).

        The states come batched from :func:`bgcrane.sea.vessel.motion_states` with the math
        library's cos and sin (those ``.at(t)`` uses): for a :class:`bgcrane.sea.vessel.MotionTable`
        the same operations on the same numbers, so the same bits as ``vessel.at(t)``; for a
        motion summed from components (``dofs_many`` a matrix product) equal to round-off.
        Any other time is evaluated as before.

        Returns:
            the number of distinct stage times tabulated.
        """

        steps = round(duration_s / dt)
        t = np.arange(steps + 1) * dt
        times = np.unique(np.concatenate([t, t + 0.5 * dt, t + dt]))
        st = motion_states(self.vessel, times, cos=_libm(math.cos), sin=_libm(math.sin))
        table = {}
        for i, ti in enumerate(times.tolist()):
            base = BaseState.trusted(
                np.array(st.position[i]),
                np.array(st.rotation[i]),
                np.array(st.linear_velocity[i]),
                np.array(st.angular_velocity[i]),
                np.array(st.linear_acceleration[i]),
                np.array(st.angular_acceleration[i]),
            )
            table[ti] = self._base_coords(base)
        self._prepared = table
        return len(table)

    def _set(self, q, v, t: float, u_winch: float = 0.0):
        """Write the vessel at t and bgcrane's (q, v) into MuJoCo's state; the base's qacc."""
        coords = self._prepared.get(t)
        if coords is None:
            coords = self._base_coords(self.vessel.at(t))
        base_qpos, base_qvel, base_qacc = coords
        # Every other coordinate at the model's qpos0 (the payload's orientation the
        # identity) and at rest, then the vessel's, the hinges' and the payload's centre.
        qpos, qvel = self._qpos_rest.copy(), np.zeros(self.model.nv)
        if self.winch:
            qpos[self._set_q] = np.concatenate([base_qpos, q[:3], q[3:6], [self._rest0 - q[6]]])
            qvel[self._set_v] = np.concatenate([base_qvel, v[:3], v[3:6], [-v[6]]])
            self.data.qpos[:], self.data.qvel[:] = qpos, qvel
            return np.append(base_qacc, -u_winch)
        qpos[self._set_q] = np.concatenate([base_qpos, q[:3], q[3:6]])
        qvel[self._set_v] = np.concatenate([base_qvel, v[:3], v[3:6]])
        self.data.qpos[:], self.data.qvel[:] = qpos, qvel
        return base_qacc

    def acceleration(self, q, v, u, *, t: float = 0.0, implicit_dt: float = 0.0) -> np.ndarray:
        """(θ̈, ẍ) from MuJoCo's M and smooth forces at the stage (q, v, t), shape (6,).

        Raises:
            InputError: ``implicit_dt`` (the rig is for explicit integrators: RK4).
        """
        if implicit_dt:
            raise InputError("integrator", "rk4 on a moving vessel", "euler")
        mj, m, d = self._mj, self.model, self.data
        u = np.asarray(u, float)
        a_base = self._set(
            np.asarray(q, float), np.asarray(v, float), t, float(u[3]) if self.winch else 0.0
        )
        ctrl = np.zeros(m.nu)
        ctrl[self._act] = u[: len(self._act)]
        d.ctrl[:] = ctrl
        mj.mj_forward(m, d)
        mj.mj_fullM(m, d, self._full)
        rhs = d.qfrc_smooth[self._free] - self._full[self._fb] @ a_base
        acc = np.linalg.solve(self._full[self._ff], rhs)
        if self.winch:
            out = acc[:7].copy()
            out[6] = u[3]
            return out
        return acc[:6].copy()

    def payload_spin(self, q, v, u, t: float) -> float:
        """The payload's angular acceleration [rad/s²] at a state: zero up to round-off (the
        wire acts through the ball's centre)."""
        mj, m, d = self._mj, self.model, self.data
        u = np.asarray(u, float)
        a_base = self._set(
            np.asarray(q, float), np.asarray(v, float), t, float(u[3]) if self.winch else 0.0
        )
        if len(self._act):
            d.ctrl[self._act] = u[: len(self._act)]
        mj.mj_forward(m, d)
        mj.mj_fullM(m, d, self._full)
        f, b = self._free, self._base
        acc = np.linalg.solve(
            self._full[np.ix_(f, f)], d.qfrc_smooth[f] - self._full[np.ix_(f, b)] @ a_base
        )
        return float(np.max(np.abs(acc[6:])))
