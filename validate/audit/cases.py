"""The audit's cases: each printed formula's symbols bound from the shipped geometry, and its
reference from Pinocchio, MuJoCo or the native model, at random states of each seed system.

A :class:`~validate.audit.search.Case` holds the symbols (true values, so that a formula is
judged on its own content), the reference value and its scale; :func:`build_cases` makes one
per (formula, system) the seed's formulas name.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

import bgcrane
from bgcrane.crane.cylinders import transformer_matrix
from bgcrane.io.equipment import load_equipment
from bgcrane.io.seed_published import (
    FORMULAS,
)

from ..engines.mujoco_backend import MujocoSystem
from ..engines.mujoco_backend import load_model as load_mjcf
from ..engines.mujoco_terms import actuator_terms, wire_tendon
from ..engines.pinocchio_backend import PinocchioModel, body_twists
from .search import Case

__all__ = ["SYSTEM_MODELS", "build_cases"]


# =============================================================================== bindings
#: Finite-difference step for the references built from Pinocchio's energies [rad, rad/s].
FD_STEP = 1e-6
SYSTEM_MODELS = ("pendulum", "arm", "crane")
#: Joint ranges sampled on the crane [rad]: slew all round, luff and knuckle inside the URDF
#: limits (the cylinder triangles are only meaningful there).
CRANE_RANGES = ((-np.pi, np.pi), (-0.1, 1.2), (-2.3, 0.2))


def _trig(th: Sequence[np.ndarray]) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    n = len(th)
    for i in range(n):
        out[f"s{i + 1}"] = np.sin(th[i])
        out[f"c{i + 1}"] = np.cos(th[i])
        for j in range(i + 1, n):
            out[f"s{i + 1}{j + 1}"] = np.sin(th[i] + th[j])
            out[f"c{i + 1}{j + 1}"] = np.cos(th[i] + th[j])
    return out


class _System:
    """Samples of one multibody model with its native and Pinocchio quantities."""

    def __init__(self, name: str, samples: int, rng: np.random.Generator):

        self.name = name
        self.model = bgcrane.load(name)
        self.pin = PinocchioModel(self.model.urdf_path, self.model.joint_names)
        n = self.model.dof
        if name == "crane":
            q = np.column_stack([rng.uniform(lo, hi, samples) for lo, hi in CRANE_RANGES])
        else:
            q = rng.uniform(-np.pi, np.pi, (samples, n))
        v = rng.uniform(-1.0, 1.0, (samples, n))
        gscale = float(np.max(np.abs(self.pin.gravity_torque(q))))
        tau = rng.uniform(-gscale, gscale, (samples, n))
        if name == "pendulum":
            tau[:] = 0.0  # the printed equation of motion is the free swing
        self.q, self.v, self.tau = q, v, tau
        self.qdd = self.pin.forward_dynamics(q, v, tau)
        self.gscale = gscale

    # -------------------------------------------------------------- native symbols
    def bind(self, q, v, qdd, tau) -> dict[str, object]:
        """Symbols of the general formulas (2.1, 3.1) from the native model."""
        m = self.model
        mm = m.mass_matrix(q)
        dm = m.mass_matrix_derivative(q)  # [b, k, i, j] = dM_ij/dq_k
        mdot = np.einsum("bkij,bk->bij", dm, v)
        grav = m.gravity_torque(q)
        dl_dq = 0.5 * np.einsum("bi,bkij,bj->bk", v, dm, v) - grav
        mv = np.einsum("bij,bj->bi", mm, v)
        pdot = np.einsum("bij,bj->bi", mm, qdd) + np.einsum("bij,bj->bi", mdot, v)
        return {
            "E": tau,
            "dL_dq": dl_dq,
            "dL_dqdot": mv,
            "ddt_dL_dqdot": pdot,
            "pdot": pdot,
            "e_prime": dl_dq,
            "T": m.kinetic_energy(q, v),
            "V": m.potential_energy(q),
            "g": -float(m.gravity_m_s2[2]),
            "th": q,
            "td": v,
            "tdd": qdd,
            "Mdot_v": np.einsum("bij,bj->bi", mdot, v),
            "dT_dq": 0.5 * np.einsum("bi,bkij,bj->bk", v, dm, v),
            "minus_dV_dq": -grav,
        }

    # -------------------------------------------------------------- Pinocchio references
    def pin_energy_gradients(self):
        """∂T/∂q, ∂L/∂q and ∂T/∂q̇ by central differences of Pinocchio's energies."""
        pin, q, v = self.pin, self.q, self.v
        n = q.shape[1]
        dT = np.zeros_like(q)
        dV = np.zeros_like(q)
        dTv = np.zeros_like(q)
        h = FD_STEP
        for k in range(n):
            e = np.zeros(n)
            e[k] = h
            dT[:, k] = (pin.kinetic_energy(q + e, v) - pin.kinetic_energy(q - e, v)) / (2 * h)
            dV[:, k] = (pin.potential_energy(q + e) - pin.potential_energy(q - e)) / (2 * h)
            dTv[:, k] = (pin.kinetic_energy(q, v + e) - pin.kinetic_energy(q, v - e)) / (2 * h)
        return dT, dT - dV, dTv

    def pin_dynamics(self):
        """Pinocchio's M, C(q, v), g, Ṁ = C + Cᵀ and the residual scale."""
        pm = self.pin
        mm = pm.mass_matrix(self.q)
        cc = pm.coriolis_matrix(self.q, self.v)
        grav = pm.gravity_torque(self.q)
        mdot = cc + np.swapaxes(cc, -1, -2)
        mqdd = np.einsum("bij,bj->bi", mm, self.qdd)
        scale = float(
            np.max(np.abs(mqdd))
            + np.max(np.abs(np.einsum("bij,bj->bi", cc, self.v)))
            + np.max(np.abs(grav))
            + np.max(np.abs(self.tau))
        )
        return mm, cc, grav, mdot, scale


def _general_cases(sys_: _System, fid: str) -> Case | None:
    """Cases of the general formulas of sections 2.1 and 3.1 on one model."""
    sym = sys_.bind(sys_.q, sys_.v, sys_.qdd, sys_.tau)
    _mm, _cc, _g, _mdot, scale = sys_.pin_dynamics()
    _dT, dL, dTv = sys_.pin_energy_gradients()
    zero = np.zeros_like(sys_.q)
    src = f"Pinocchio ({sys_.name})"
    if fid == "2.1.lagrange_equation":
        return Case(sym, zero, src + ": aba's motion", kind="residual", scale=scale)
    if fid == "2.1.lagrangian":
        ref = sys_.pin.kinetic_energy(sys_.q, sys_.v) - sys_.pin.potential_energy(sys_.q)
        return Case(sym, ref, src + ": T − V", up_to_constant=True)
    if fid == "3.1.momentum":
        return Case(sym, dTv, src + ": ∂T/∂q̇ (central differences)")
    if fid == "3.1.generalised_force":
        return Case(sym, dL, src + ": ∂L/∂q (central differences)")
    if fid == "3.1.momentum_equation":
        return Case(sym, zero, src + ": aba's motion", kind="residual", scale=scale)
    return None


def _pendulum_cases(sys_: _System) -> dict[str, Case]:
    chain = sys_.model.chain
    body = chain.bodies[0]
    joint = chain.joints[0]
    axis = joint.axis / np.linalg.norm(joint.axis)
    q, v, qdd = sys_.q[:, 0], sys_.v[:, 0], sys_.qdd[:, 0]
    jc = sys_.model.point_jacobian(sys_.q, body.name, body.com_m)[:, :, 0]  # (S, 3)
    tangent = jc / np.linalg.norm(jc, axis=-1, keepdims=True)
    tip = chain.frames[sys_.model.tip_frame].placement[:3, 3]
    sym: dict[str, object] = {
        "m": body.mass_kg,
        "l": float(np.linalg.norm(tip)),
        "I": float(axis @ body.inertia_com @ axis),
        "g": 9.81,
        "th": q,
        "td": v,
        "tdd": qdd,
        "v": np.einsum("bi,bi->b", tangent, jc * v[:, None]),
    }
    mm, _cc, _grav, mdot, scale = sys_.pin_dynamics()
    _dT, dL, _dTv = sys_.pin_energy_gradients()
    _com, vcom, _tw, _en = body_twists(sys_.pin, sys_.q, sys_.v)
    inertia_pin = np.array(sys_.pin.model.inertias[1].inertia)
    T = sys_.pin.kinetic_energy(sys_.q, sys_.v)
    src = "Pinocchio (pendulum)"
    return {
        "2.2.kinetic_energy.parts": Case(sym, T, src + ": kinetic energy"),
        "2.2.kinetic_energy.closed": Case(sym, T, src + ": kinetic energy"),
        "2.2.com_speed": Case(
            sym, np.einsum("bi,bi->b", tangent, vcom[:, 0]), src + ": COM velocity along its path"
        ),
        "2.2.inertia": Case(
            sym, np.full(q.shape, axis @ inertia_pin @ axis), src + ": the body's COM inertia"
        ),
        "2.2.potential_energy": Case(
            sym, sys_.pin.potential_energy(sys_.q), src + ": potential energy", up_to_constant=True
        ),
        "2.2.ddt_dL_dthetadot": Case(
            sym,
            (np.einsum("bij,bj->bi", mm, sys_.qdd) + np.einsum("bij,bj->bi", mdot, sys_.v))[:, 0],
            src + ": M θ̈ + Ṁ θ̇",
        ),
        "2.2.dL_dtheta": Case(sym, dL[:, 0], src + ": ∂L/∂θ (central differences)"),
        "2.2.equation_of_motion": Case(
            sym, np.zeros(q.shape), src + ": aba's free swing", kind="residual", scale=scale
        ),
    }


def _arm_cases(sys_: _System) -> dict[str, Case]:
    model = sys_.model
    chain = model.chain
    b1, b2 = chain.bodies
    ax1 = chain.joints[0].axis / np.linalg.norm(chain.joints[0].axis)
    ax2 = chain.joints[1].axis / np.linalg.norm(chain.joints[1].axis)
    q, v, qdd, tau = sys_.q, sys_.v, sys_.qdd, sys_.tau
    vc1 = np.einsum("bij,bj->bi", model.point_jacobian(q, b1.name, b1.com_m), v)
    vc2 = np.einsum("bij,bj->bi", model.point_jacobian(q, b2.name, b2.com_m), v)
    sym: dict[str, object] = {
        "m1": b1.mass_kg,
        "m2": b2.mass_kg,
        "r1": float(b1.com_m[0]),
        "r2": float(b2.com_m[0]),
        "l1": float(chain.joints[1].origin[0, 3]),
        "l2": float(chain.frames[model.tip_frame].placement[0, 3]),
        "I1": float(ax1 @ b1.inertia_com @ ax1),
        "I2": float(ax2 @ b2.inertia_com @ ax2),
        "g": 9.81,
        "th1": q[:, 0],
        "th2": q[:, 1],
        "td1": v[:, 0],
        "td2": v[:, 1],
        "td12": v[:, 0] + v[:, 1],
        "tdd1": qdd[:, 0],
        "tdd2": qdd[:, 1],
        "E1": tau[:, 0],
        "E2": tau[:, 1],
        "v1": np.linalg.norm(vc1, axis=-1),
        "v2": np.linalg.norm(vc2, axis=-1),
        **_trig([q[:, 0], q[:, 1]]),
    }
    gen = sys_.bind(q, v, qdd, tau)
    sym["dT_dq"] = gen["dT_dq"]
    sym["minus_dV_dq"] = gen["minus_dV_dq"]
    sym["Mdot_v"] = gen["Mdot_v"]
    mm, _cc, _g, mdot, scale = sys_.pin_dynamics()
    _dT, dL, _dTv = sys_.pin_energy_gradients()
    com, vcom, _tw, _en = body_twists(sys_.pin, sys_.q, sys_.v)
    z0 = float(chain.joints[0].origin[2, 3])
    src = "Pinocchio (arm)"
    T = sys_.pin.kinetic_energy(q, v)
    pdot = np.einsum("bij,bj->bi", mm, qdd) + np.einsum("bij,bj->bi", mdot, v)
    cases = {
        "2.3.kinetic_energy": Case(sym, T, src + ": kinetic energy"),
        "2.3.x1": Case(sym, com[:, 0, 0], src + ": COM 1 world x"),
        "2.3.y1": Case(sym, com[:, 0, 2] - z0, src + ": COM 1 height above the shoulder"),
        "2.3.xd1": Case(sym, vcom[:, 0, 0], src + ": COM 1 velocity x"),
        "2.3.yd1": Case(sym, vcom[:, 0, 2], src + ": COM 1 velocity z"),
        "2.3.x2": Case(sym, com[:, 1, 0], src + ": COM 2 world x"),
        "2.3.y2": Case(sym, com[:, 1, 2] - z0, src + ": COM 2 height above the shoulder"),
        "2.3.xd2": Case(sym, vcom[:, 1, 0], src + ": COM 2 velocity x"),
        "2.3.yd2": Case(sym, vcom[:, 1, 2], src + ": COM 2 velocity z"),
        "2.3.potential_energy": Case(
            sym, sys_.pin.potential_energy(q), src + ": potential energy", up_to_constant=True
        ),
        "2.3.M11": Case(sym, mm[:, 0, 0], src + ": crba M[0,0]"),
        "2.3.M12": Case(sym, mm[:, 0, 1], src + ": crba M[0,1]"),
        "2.3.M21": Case(sym, mm[:, 1, 0], src + ": crba M[1,0]"),
        "2.3.M22": Case(sym, mm[:, 1, 1], src + ": crba M[1,1]"),
        "2.3.ddt_dL_dthetadot": Case(sym, pdot, src + ": M θ̈ + Ṁ θ̇", extra_terms={"Mdot_v": "Ṁ θ̇"}),
        "2.3.dL_dtheta": Case(
            sym,
            dL,
            src + ": ∂L/∂θ (central differences)",
            extra_terms={"dT_dq": "∂T/∂θ", "minus_dV_dq": "−∂V/∂θ"},
        ),
        "2.3.equation_of_motion": Case(
            sym, np.zeros_like(q), src + ": aba's motion", kind="residual", scale=scale
        ),
    }
    return cases


def _crane_geometry(model, equipment):
    """The seed's a', b', a, b, c of each cylinder (magnitudes) from the mounts, see 6.*."""
    chain = model.chain
    out = {}
    for k, cyl in enumerate(equipment.cylinders.values(), start=1):
        j = chain.joint_names.index(cyl.joint)
        joint = chain.joints[j]
        hinge = joint.origin[:3, 3]
        e_parent = hinge / np.linalg.norm(hinge)
        if j + 1 < chain.dof:
            nxt = chain.joints[j + 1].origin[:3, 3]
        else:
            nxt = chain.frames[model.tip_frame].placement[:3, 3]
        e_child = nxt / np.linalg.norm(nxt)
        base = chain.frames[cyl.base_link].placement
        u0 = base[:3, :3] @ cyl.base_point_m + base[:3, 3] - hinge
        rod = chain.frames[cyl.rod_link].placement
        w0 = rod[:3, :3] @ cyl.rod_point_m + rod[:3, 3]
        out[f"a{k}"] = abs(float(u0 @ e_parent))
        out[f"c{k}_1"] = float(np.linalg.norm(u0 - (u0 @ e_parent) * e_parent))
        out[f"b{k}"] = abs(float(w0 @ e_child))
        out[f"c{k}_2"] = float(np.linalg.norm(w0 - (w0 @ e_child) * e_child))
    return out


def _crane_cases(sys_: _System) -> dict[str, Case]:

    model = sys_.model
    chain = model.chain
    column, boom, jib = chain.bodies
    q, v = sys_.q, sys_.v
    S, n = q.shape
    mm_n = model.mass_matrix(q)
    dm = model.mass_matrix_derivative(q)  # [b, k, i, j]
    cor_n = model.coriolis_matrix(q, v)
    # Christoffel symbols c_ijk = ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i), native.
    chris = 0.5 * (
        np.einsum("bkij->bijk", dm) + np.einsum("bjik->bijk", dm) - np.einsum("bijk->bijk", dm)
    )
    sym: dict[str, object] = {
        "m2": boom.mass_kg,
        "m3": jib.mass_kg,
        "l1": float(chain.joints[2].origin[0, 3]),
        "l2": float(chain.frames[model.tip_frame].placement[0, 3]),
        "r1": float(boom.com_m[0]),
        "r2": float(jib.com_m[0]),
        "Iz1": float(column.inertia_com[2, 2]),
        "Ix2": float(boom.inertia_com[1, 1]),
        "Iy2": float(boom.inertia_com[0, 0]),
        "Iz2": float(boom.inertia_com[2, 2]),
        "Ix3": float(jib.inertia_com[1, 1]),
        "Iy3": float(jib.inertia_com[0, 0]),
        "Iz3": float(jib.inertia_com[2, 2]),
        "g": 9.81,
        "th": q,
        "td": v,
        "M": mm_n,
        "I": mm_n,
        "C": cor_n,
        "dI_dtheta": cor_n,
        **{f"th{i + 1}": q[:, i] for i in range(n)},
        **{f"td{i + 1}": v[:, i] for i in range(n)},
        **_trig([q[:, 0], q[:, 1], q[:, 2]]),
    }
    for i, j, k in itertools.product(range(3), repeat=3):
        name = f"C{i + 1}{j + 1}{k + 1}"
        if name != "C211":
            sym[name] = chris[:, i, j, k]
    undefined: dict[str, tuple[object, str]] = {
        "C211": (chris[:, 1, 0, 0], "the Christoffel symbol c_211 of the model"),
        "I_1": (sym["l1"], "l_1 (the boom length)"),
    }
    # Section 4 per-link stacks: body axes at the COM.
    names = [b.name for b in chain.bodies]
    rot = np.stack([model.frame_placement(q, nm)[:, :3, :3] for nm in names], axis=1)
    jlin = model.com_jacobians(q)  # (S, links, 3, n) world
    jang = np.stack([model.frame_jacobian(q, nm)[:, 3:] for nm in names], axis=1)
    rt = np.swapaxes(rot, -1, -2)
    j_local = np.concatenate([rt @ jlin, rt @ jang], axis=-2)  # (S, links, 6, n)
    m_i = np.array([b.mass_kg for b in chain.bodies])
    big_m = np.zeros((len(names), 6, 6))
    for li, b in enumerate(chain.bodies):
        big_m[li, :3, :3] = b.mass_kg * np.eye(3)
        big_m[li, 3:, 3:] = b.inertia_com
    sym["v_i"] = np.einsum("blij,bj->bli", j_local, v)
    sym["m_i"] = m_i
    sym["h_i"] = np.stack(
        [model.point_position(q, b.name, b.com_m)[:, 2] for b in chain.bodies], axis=1
    )
    undefined["J_i"] = (j_local, "the model's COM Jacobians in body axes")
    undefined["M_i"] = (big_m, "diag(m_i, m_i, m_i, I_i) from the URDF")
    # Cylinders.
    eq = load_equipment()
    sym.update(_crane_geometry(model, eq))
    for k, cyl in enumerate(eq.cylinders.values(), start=1):
        p_b = model.point_position(q, cyl.base_link, cyl.base_point_m)
        p_r = model.point_position(q, cyl.rod_link, cyl.rod_point_m)
        hinge = model.frame_position(q, cyl.rod_link)
        u, w = p_b - hinge, p_r - hinge
        nu, nw = np.linalg.norm(u, axis=-1), np.linalg.norm(w, axis=-1)
        cosang = np.clip(np.einsum("bi,bi->b", u, w) / (nu * nw), -1.0, 1.0)
        sym[f"th{k + 1}p"] = np.arccos(cosang)
        sym[f"a{k}p"] = float(nu[0])
        sym[f"b{k}p"] = float(nw[0])
        sym[f"L{k}"] = np.linalg.norm(p_r - p_b, axis=-1)
    sym["T"] = transformer_matrix(model, eq, q, method="general")
    rng = np.random.default_rng(12345)
    limits = np.array(
        [eq.slew_motor.max_torque_n_m] + [c.max_force_n for c in eq.cylinders.values()]
    )
    force = rng.uniform(-1.0, 1.0, (S, 3)) * limits
    sym["F"] = force
    sym["J"] = model.tip_jacobian(q)
    # References.
    mm, cc, grav, _mdot, _scale = sys_.pin_dynamics()
    dT, _dL, dTv = sys_.pin_energy_gradients()
    _com, _vcom, twist, energy = body_twists(sys_.pin, sys_.q, sys_.v)
    pin = sys_.pin
    chris_pin = np.zeros((S, 3, 3, 3))
    for k in range(3):
        e = np.zeros((S, 3))
        e[:, k] = 1.0
        chris_pin[:, :, :, k] = pin.coriolis_matrix(q, e)
    h = FD_STEP
    mdot_fd = (pin.mass_matrix(q + h * v) - pin.mass_matrix(q - h * v)) / (2 * h)
    mj = MujocoSystem.from_model(load_mjcf("crane", without_payload=True))
    ids = mj.actuator_ids(["slew_motor", "boom_cylinder_force", "jib_cylinder_force"])
    lengths, moments, qfrc = actuator_terms(mj, ids, q, force)
    jtip = pin.frame_jacobian(q, model.tip_frame)[:, :3]
    src = "Pinocchio (crane)"
    msrc = "MuJoCo (crane)"
    gdiag = np.zeros((S, 3, 3))
    for i in range(3):
        gdiag[:, i, i] = -grav[:, i]
    cases = {
        "4.com_velocity": Case(sym, twist.reshape(S, 3, 6), src + ": body twists at the COMs"),
        "4.link_kinetic_energy": Case(sym, energy, src + ": ½ vᵀ I v per body"),
        "4.link_kinetic_energy.jacobian": Case(sym, energy, src + ": ½ vᵀ I v per body"),
        "4.kinetic_energy": Case(sym, pin.kinetic_energy(q, v), src + ": kinetic energy"),
        "4.mass_matrix.sum": Case(sym, mm, src + ": crba"),
        "4.potential_energy": Case(sym, pin.potential_energy(q), src + ": potential energy"),
        "4.lagrangian": Case(
            sym, pin.kinetic_energy(q, v) - pin.potential_energy(q), src + ": T − V"
        ),
        "4.I11": Case(sym, mm[:, 0, 0], src + ": crba M[0,0]"),
        "4.I22": Case(sym, mm[:, 1, 1], src + ": crba M[1,1]"),
        "4.I23": Case(sym, mm[:, 1, 2], src + ": crba M[1,2]"),
        "4.I32": Case(sym, mm[:, 2, 1], src + ": crba M[2,1]"),
        "4.I33": Case(sym, mm[:, 2, 2], src + ": crba M[2,2]"),
        "4.I_zero": Case(
            sym,
            np.stack([mm[:, 0, 1], mm[:, 0, 2], mm[:, 1, 0], mm[:, 2, 0]], axis=-1),
            src + ": crba",
            scale=float(np.max(np.abs(mm))),
        ),
        "4.momentum": Case(sym, dTv, src + ": ∂T/∂θ̇ (central differences)"),
        "4.dT_dtheta": Case(sym, dT, src + ": ∂T/∂θ (central differences)"),
        "4.C_matrix": Case(sym, cc, src + ": computeCoriolisMatrix", undefined=undefined),
        "4.C_is_dI_dtheta": Case(sym, mdot_fd, src + ": İ (central differences of crba)"),
        "4.dV_dtheta": Case(sym, grav, src + ": computeGeneralizedGravity"),
        "6.gravity_transformer": Case(
            sym, gdiag, src + ": diag(−g(θ))", scale=float(np.max(np.abs(grav)))
        ),
        "6.actuator_transformer": Case(sym, moments, msrc + ": actuator moments (dL/dθ)ᵀ"),
        "6.joint_torques": Case(sym, qfrc, msrc + ": qfrc_actuator"),
        "6.L1": Case(sym, lengths[:, 1], msrc + ": boom cylinder tendon length"),
        "6.L2": Case(sym, lengths[:, 2], msrc + ": jib cylinder tendon length"),
        "6.theta2": Case(sym, q[:, 1], "the sampled joint angle θ2", kind="angle"),
        "6.theta3": Case(sym, q[:, 2], "the sampled joint angle θ3", kind="angle"),
        "6.tip_jacobian": Case(sym, jtip, src + ": frame Jacobian of jib_tip (linear rows)"),
        "6.tip_velocity": Case(sym, np.einsum("bij,bj->bi", jtip, v), src + ": jib_tip velocity"),
    }
    christoffel = {
        "4.C112": (0, 0, 1),
        "4.C113": (0, 0, 2),
        "4.C121": (0, 1, 0),
        "4.C131": (0, 2, 0),
        "4.C223": (1, 1, 2),
        "4.C232": (1, 2, 1),
        "4.C233": (1, 2, 2),
        "4.C233.repeated": (1, 2, 2),
        "4.C311": (2, 0, 0),
        "4.C322": (2, 1, 1),
    }
    cscale = float(np.max(np.abs(chris_pin)))
    for fid, (i, j, k) in christoffel.items():
        cases[fid] = Case(
            sym,
            chris_pin[:, i, j, k],
            src + f": Christoffel c_{i + 1}{j + 1}{k + 1} (C(q, e_{k + 1}))",
            scale=cscale,
        )
    for fid in (
        "4.com_velocity",
        "4.link_kinetic_energy",
        "4.link_kinetic_energy.jacobian",
        "4.mass_matrix.sum",
        "4.C112",
        "4.C113",
    ):
        cases[fid].undefined = undefined
    return cases


def _wire_cases(samples: int, rng: np.random.Generator) -> dict[str, Case]:
    eq = load_equipment()
    wire, payload = eq.wire, eq.payload
    mj = MujocoSystem.from_model(load_mjcf("crane"))
    m, d = mj.model, mj.data
    tid, k_mj, c_mj, l0 = wire_tendon(m)
    crane = bgcrane.load("crane")
    dz = np.zeros(samples)
    zdot = np.zeros(samples)
    tension = np.zeros(samples)
    qa = int(m.jnt_dofadr[mj.free_joint])
    for s in range(samples):
        qc = np.array([rng.uniform(lo, hi) for lo, hi in CRANE_RANGES])
        tip = crane.point_position(qc, wire.link, wire.point_m)
        direction = np.array([*rng.normal(0.0, 0.2, 2), -1.0])
        direction /= np.linalg.norm(direction)
        stretch = rng.uniform(0.005, 0.05)  # taut: 'the wire is assumed always tensioned'
        pos = tip + direction * (l0 + stretch)
        state_q = np.concatenate([qc, pos])
        state_v = rng.uniform(-0.3, 0.3, 6)
        # The stretch rate set so that the damper force is at most 1e-3 of the spring's:
        # there every wire law MuJoCo has had is the seed's F = k Δz + c ż, a cable
        # (MuJoCo >= 4.1) up to its cubic term (D/S)³/2 ≤ 5e-10 of F, far below the
        # audit's 1e-7, while the damping term (~1e-3 of F) is still seen.
        jac = crane.point_jacobian(qc, wire.link, wire.point_m)
        rate = rng.uniform(-1.0, 1.0) * 1e-3 * k_mj * stretch / c_mj
        rel = state_v[3:] - jac @ state_v[:3]
        state_v[3:] += (rate - float(rel @ direction)) * direction
        mj.set_state(state_q, state_v)
        hook = d.xpos[m.jnt_bodyid[mj.free_joint]]
        unit = (hook - tip) / np.linalg.norm(hook - tip)
        dz[s] = float(d.ten_length[tid]) - l0
        zdot[s] = float(d.ten_velocity[tid])
        passive = d.qfrc_spring[qa : qa + 3] + d.qfrc_damper[qa : qa + 3]
        tension[s] = -float(passive @ unit)
    ones = np.ones(samples)
    area_mj = k_mj * wire.unstretched_length_m / wire.e_modulus_pa
    sym: dict[str, object] = {
        "E": wire.e_modulus_pa,
        "A": area_mj,
        "l": wire.unstretched_length_m,
        "d": wire.diameter_m,
        "m": payload.mass_kg,
        "k": k_mj,
        "c_d": c_mj,
        "dz": dz,
        "zdot": zdot,
    }
    src = "MuJoCo (crane with wire)"
    return {
        "5.force": Case(sym, tension, src + ": wire tension from qfrc_spring + qfrc_damper"),
        "5.stiffness": Case(sym, k_mj * ones, src + ": tendon stiffness"),
        "5.area": Case(
            sym, area_mj * ones, src + ": area implied by the tendon stiffness, k l / E"
        ),
        "5.damping": Case(sym, c_mj * ones, src + ": tendon damping"),
    }


def build_cases(*, samples: int = 24, seed: int = 0) -> dict[tuple[str, str], Case]:
    """Every (formula id, system) case of the audit.

    Args:
        samples: random states per system.
        seed: seed of the random states.

    Returns:
        {(formula_id, system): Case}.
    """
    rng = np.random.default_rng(seed)
    cases: dict[tuple[str, str], Case] = {}
    systems = {name: _System(name, samples, rng) for name in SYSTEM_MODELS}
    for f in FORMULAS.values():
        if f.system == "all":
            for name, s in systems.items():
                c = _general_cases(s, f.id)
                if c is not None:
                    cases[(f.id, name)] = c
    for fid, c in _pendulum_cases(systems["pendulum"]).items():
        cases[(fid, "pendulum")] = c
    for fid, c in _arm_cases(systems["arm"]).items():
        cases[(fid, "arm")] = c
    for fid, c in _crane_cases(systems["crane"]).items():
        cases[(fid, "crane")] = c
    for fid, c in _wire_cases(samples, rng).items():
        cases[(fid, "wire")] = c
    return cases
