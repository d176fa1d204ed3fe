"""A curated mutation check: small wrong versions of the core formulas that the suite must kill.

Each mutant is one textual edit of one source file (a sign, a factor, a stage, a branch). For
each, the repository's tracked files are copied to a temporary folder, the edit is applied
there (never to the working tree), and the tests that should notice run against the copy
(``PYTHONPATH`` first, so the copy is what imports). A mutant is *killed* when those tests
fail. Before any mutant, the same tests run on the unmutated copy and must pass, so a kill is
never a test that was failing anyway.

Usage: ``python tools/mutants.py [--only ID ...] [--list]``; ``bash tools/mutants.sh`` sets up
the environment first. The last line printed is ``N killed of M``; the exit status is 0 only
when every mutant is killed.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Mutant:
    """One edit and the tests that must kill it.

    Attributes:
        id: short name.
        path: the file, relative to the repository.
        old: the exact text replaced (it must occur once).
        new: its replacement.
        tests: pytest arguments (files, node ids, ``-k`` expressions).
        what: what the edit breaks, in words.
    """

    id: str
    path: str
    old: str
    new: str
    tests: tuple[str, ...]
    what: str


MUTANTS = (
    Mutant(
        "christoffel_transposed",
        "bgcrane/rigid/model.py",
        "return 0.5 * (a + b - c)",
        "return 0.5 * (a - b + c)",
        ("tests/test_static_pinocchio.py",),
        "the Christoffel symbols give Cᵀ instead of C",
    ),
    Mutant(
        "cylinder_arm_1e-6",
        "bgcrane/crane/cylinders.py",
        "    return ab * sin_t / sqrt(tri.a_m**2 + tri.b_m**2 - 2.0 * ab * cos_t)\n",
        "    return ab * sin_t / sqrt(tri.a_m**2 + tri.b_m**2 - 2.0 * ab * cos_t) * (1 + 1e-6)\n",
        ("tests/test_rollouts.py", "-k", "budget or rk4_trajectories_agree"),
        "the cylinders' moment arm dL/dθ is 1e-6 too large (the energy budget must see it)",
    ),
    Mutant(
        "physical_wire_dissipates_when_slack",
        "bgcrane/crane/system.py",
        "        wire = (tension - self.stiffness_n_m * stretch) * rate\n",
        "        wire = (tension - self.stiffness_n_m * stretch) * rate\n"
        '        if self.wire_semantics == "physical":\n'
        "            wire = self.damping_n_s_m * rate * rate\n",
        ("tests/test_rollouts.py", "-k", "physical"),
        "the physical wire's dissipation is c l̇² whether or not it is slack",
    ),
    Mutant(
        "cable_law_factor",
        "bgcrane/laws/wire.py",
        "ops.where(pull, 4.0 * s2, s2)",
        "ops.where(pull, s2, s2)",
        ("tests/test_bondgraph_seed.py", "-k", "wire"),
        "the smooth cable's lengthening branch uses √(S² + D²) instead of √(4S² + D²)",
    ),
    Mutant(
        "physical_wire_pulls_when_slack",
        "bgcrane/laws/wire.py",
        "return ops.where(stretch > 0.0, ops.maximum(spring + damper, 0.0), 0.0)",
        "return ops.maximum(spring + damper, 0.0)",
        ("tests/test_rollouts.py", "-k", "slack_wire_laws"),
        "the physical wire's damper pulls a slack wire",
    ),
    Mutant(
        "slack_damped_damper_1e-3",
        "bgcrane/laws/wire.py",
        '    if law == "slack_damped":\n        return spring + damper\n',
        '    if law == "slack_damped":\n        return spring + 0.999 * damper\n',
        ("tests/test_bondgraph_seed.py", "-k", "wire"),
        "the slack-damped law's damper is 0.1 % weak",
    ),
    Mutant(
        "closed_form_gravity_sign",
        "bgcrane/rigid/closed_form.py",
        "g2=(p.m2 * p.r1 + p.m3 * p.l1) * _G * c2 + p.m3 * _G * p.r2 * c23,",
        "g2=(p.m2 * p.r1 + p.m3 * p.l1) * _G * c2 - p.m3 * _G * p.r2 * c23,",
        ("tests/test_static_pinocchio.py", "-k", "closed_form"),
        "one term of the crane's closed-form g₂ has the wrong sign",
    ),
    Mutant(
        "generic_gravity_sign",
        "bgcrane/rigid/model.py",
        'return -np.einsum("bax,bax->ba", kin.S, f_sub)',
        'return np.einsum("bax,bax->ba", kin.S, f_sub)',
        ("tests/test_static_pinocchio.py",),
        "the generic builder's gravity torque has the wrong sign",
    ),
    Mutant(
        "rk4_third_stage",
        "bgcrane/numerics/integrators.py",
        "q3, v3 = q + 0.5 * dt * v2, v + 0.5 * dt * a2",
        "q3, v3 = q + 0.5 * dt * v2, v + 0.5 * dt * a1",
        ("tests/test_integrators.py",),
        "RK4's third stage uses the first stage's acceleration",
    ),
    Mutant(
        "compiled_rk4_weight",
        "bgcrane/numerics/emit.py",
        'f"            y{j} = y{j} + ((((f{j} + g{j} * 2.0) + p{j} * 2.0) + r{j}) * sixth)"',
        'f"            y{j} = y{j} + ((((f{j} + g{j} * 2.0) + p{j} * 2.0) + r{j}'
        ' * 1.0000001) * sixth)"',
        ("tests/test_jit.py", "-k", "rollout"),
        "the compiled RK4's last stage weight is 1e-7 off",
    ),
    Mutant(
        "euler_explicit_damping",
        "bgcrane/numerics/integrators.py",
        "a = system.acceleration(q, v, u, implicit_dt=dt_s)",
        "a = system.acceleration(q, v, u)",
        ("tests/test_integrators.py",),
        "Euler treats the joint damping explicitly (MuJoCo's is implicit)",
    ),
    Mutant(
        "budget_work_sign",
        "validate/stages/scenario_runs.py",
        '"residual": total - total[0] - w_act + w_diss,',
        '"residual": total - total[0] + w_act + w_diss,',
        ("tests/test_rollouts.py", "-k", "budget"),
        "the energy budget adds the actuators' work instead of subtracting it",
    ),
    Mutant(
        "budget_dissipation_trapezoid_half",
        "validate/stages/scenario_runs.py",
        "w_diss = _cumulative(t, np.asarray(traj.dissipation_w))",
        "w_diss = 0.5 * _cumulative(t, np.asarray(traj.dissipation_w))",
        ("tests/test_rollouts.py", "-k", "budget"),
        "the energy budget counts half the dissipated work",
    ),
    Mutant(
        "tip_jacobian_sign",
        "bgcrane/crane/system.py",
        "(-rho * s1, -up * c1, -l2 * s23 * c1),",
        "(-rho * s1, up * c1, -l2 * s23 * c1),",
        ("tests/test_closed_form_paths.py",),
        "one entry of the sheave's closed-form Jacobian has the wrong sign",
    ),
    Mutant(
        "wire_spring_energy_double",
        "bgcrane/crane/system.py",
        "        wire = 0.5 * self.stiffness_n_m * stretch * stretch\n",
        "        wire = self.stiffness_n_m * stretch * stretch\n",
        ("tests/test_rollouts.py", "-k", "energy_functions"),
        "the wire's spring energy is k x² instead of ½ k x²",
    ),
    Mutant(
        "moving_base_coriolis_dropped",
        "bgcrane/rigid/moving_base.py",
        "            acc = acc + _mv(crm(vel), sv)\n",
        "            acc = acc + 0.0 * _mv(crm(vel), sv)\n",
        ("tests/test_moving_base.py",),
        "the moving-base Newton-Euler drops the velocity-product acceleration V × S q̇",
    ),
    Mutant(
        "link_frame_newton_euler_coriolis_dropped",
        "bgcrane/rigid/newton_euler.py",
        "            acc_new = _add(acc_new, _cross(lin_new, sqd))\n",
        "            acc_new = acc_new\n",
        ("tests/test_fast_vessel.py", "-k", "newton_euler"),
        "Newton-Euler in link frames drops the linear part of V × S q̇ at revolute joints",
    ),
    Mutant(
        "vessel_kernel_midpoint_time",
        "bgcrane/offshore/vessel_loop.py",
        "base(t + half, tab)",
        "base(t, tab)",
        ("tests/test_fast_vessel.py", "-k", "kernel_follows and numba"),
        "the compiled vessel rollout takes the deck's motion at the step start for the midpoints",
    ),
    Mutant(
        "motion_table_quartic_coefficient",
        "bgcrane/sea/vessel.py",
        "-15.0 * delta + 8.0 * d0 + 7.0 * d1 + 1.5 * s0 - s1,",
        "-15.0 * delta + 8.0 * d0 + 7.0 * d1 + 1.5 * s0 + s1,",
        ("tests/test_fast_vessel.py", "-k", "motion_table"),
        "the quintic Hermite spline's u⁴ coefficient has a wrong sign on the end acceleration",
    ),
    Mutant(
        "winch_damper_on_total_rate",
        "bgcrane/crane/system.py",
        "stretch, tension = self._tension(length, rate - payout_rate, rest)",
        "stretch, tension = self._tension(length, rate, rest)",
        ("tests/test_winch.py", "-k", "mujoco"),
        "the wire's damper acts on l̇ instead of the stretch rate l̇ − L̇₀ of a paid-out wire",
    ),
    Mutant(
        "winch_power_sign",
        "bgcrane/crane/system.py",
        "winch = zero if self.winch is None else -tension * payout_rate",
        "winch = zero if self.winch is None else tension * payout_rate",
        ("tests/test_winch.py", "-k", "budget"),
        "the winch's power into the system has the wrong sign",
    ),
    Mutant(
        "winch_power_limit_ignored",
        "bgcrane/crane/winch.py",
        "cap = pmax / o.maximum(tension, pmax / vmax)",
        "cap = vmax",
        ("tests/test_winch.py", "-k", "limits"),
        "the drive ignores its power limit",
    ),
    Mutant(
        "ahc_feedforward_sign",
        "bgcrane/control/ahc.py",
        "return tip_az + feedback if self.accel_feedforward else feedback",
        "return feedback - tip_az if self.accel_feedforward else feedback",
        ("tests/test_ahc.py", "-k", "compiled_loop or pure_heave"),
        "the heave compensation's acceleration feed-forward has the wrong sign",
    ),
    Mutant(
        "vessel_angular_acceleration_term",
        "bgcrane/sea/vessel.py",
        "+ ddp * y_axis[k] + dp * a1[k]",
        "+ ddp * y_axis[k]",
        ("tests/test_vessel.py",),
        "the vessel's angular acceleration misses the ψ̇ ẑ × θ̇ R_z ŷ term",
    ),
    Mutant(
        "fmu_vessel_extrapolation",
        "bgcrane/sea/vessel.py",
        "x = [x0[i] + (xd0[i] * tau + (0.5 * xdd0[i]) * (tau * tau)) for i in range(6)]",
        "x = [x0[i] + (xd0[i] * tau + xdd0[i] * (tau * tau)) for i in range(6)]",
        ("tests/test_fmu_export.py", "-k", "ned"),
        "the FMU extrapolates its vessel inputs with a t² instead of ½ t² term",
    ),
    Mutant(
        "fmu_vessel_ned_yaw",
        "bgcrane/sea/vessel.py",
        "MSS_TO_Z_UP = np.array([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])",
        "MSS_TO_Z_UP = np.array([1.0, -1.0, -1.0, 1.0, -1.0, 1.0])",
        ("tests/test_fmu_export.py", "-k", "ned"),
        "the FMU's NED yaw input turns the ship the wrong way",
    ),
    Mutant(
        "floating_coriolis_bar",
        "bgcrane/rigid/floating.py",
        "b = 0.5 * (crf(tw) @ inertia - inertia @ crm(tw) + _bar_force(h))",
        "b = 0.5 * (crf(tw) @ inertia - inertia @ crm(tw))",
        ("tests/test_floating.py", "-k", "pinocchio_free_flyer and solo12"),
        "the floating base's Coriolis matrix loses the (I v)×̄* term of Echeandia-Wensing's B",
    ),
    Mutant(
        "free_joint_axes_rate",
        "validate/engines/mujoco_free_joint.py",
        "out[:3] = rot @ np.cross(v[3:6], v[:3])",
        "out[:3] = 0.0 * rot @ np.cross(v[3:6], v[:3])",
        ("tests/test_floating.py", "-k", "free_joint_geometry"),
        "MuJoCo's free-joint accelerations compared without the rotating axes' term Ṫ v",
    ),
    Mutant(
        "formula_units_sum",
        "validate/audit/formula_units.py",
        "if left is not None and right is not None and left != right:",
        "if left is not None and right is not None and left != right and False:",
        ("tests/test_formula_audit.py", "-k", "dimensionally"),
        "the formula audit adds terms of different units without a word",
    ),
    Mutant(
        "two_port_back_effort_sign",
        "bgcrane/bondgraph/signal_flow.py",
        '((ba.index, "e"), (bb.index, ob), lambda m, x, sg: sg * (m.T @ x)),',
        '((ba.index, "e"), (bb.index, ob), lambda m, x, sg: -sg * (m.T @ x)),',
        ("tests/test_bondgraph_textbook.py", "-k", "gyrator or drivetrain"),
        "a transformer's or gyrator's back effort (a motor's back-EMF) has the wrong sign: "
        "power is created",
    ),
    Mutant(
        "oil_work_pressure_is_p",
        "bgcrane/laws/oil.py",
        "return -beta_pa * ops_for(p_pa).expm1(-p_pa / beta_pa)",
        "return p_pa",
        ("tests/test_hydraulics.py", "-k", "every_instant"),
        "the oil port carries p instead of the work pressure: the chamber's energy no longer "
        "has it as its gradient, and the oil creates or loses energy (p²/2β)",
    ),
    Mutant(
        "orifice_density_factor",
        "bgcrane/laws/oil.py",
        "* math.sqrt(2.0 / density_kg_m3)",
        "* math.sqrt(1.0 / density_kg_m3)",
        ("tests/test_hydraulics.py", "-k", "steady_state"),
        "the orifice law drops Bernoulli's factor 2: every valve passes 29 % too little oil",
    ),
    Mutant(
        "rod_side_area",
        "bgcrane/hydraulics/parameters.py",
        "return math.pi * (self.piston_diameter_m**2 - self.rod_diameter_m**2) / 4.0",
        "return math.pi * (self.piston_diameter_m**2 + self.rod_diameter_m**2) / 4.0",
        ("tests/test_hydraulics.py", "-k", "outreach"),
        "the rod side's annulus gets the rod's area added instead of removed",
    ),
    Mutant(
        "chamber_wall_effort",
        "bgcrane/hydraulics/chamber.py",
        "lambda v, env: np.array([self.pressure(x_of(env), self.volume_m3(env))]),",
        "lambda v, env: np.array([self.work_pressure(x_of(env), self.volume_m3(env))]),",
        ("tests/test_hydraulics.py", "-k", "graph_equals"),
        "the chamber pushes its piston with the work pressure instead of the pressure",
    ),
    Mutant(
        "eliminated_mass_sign",
        "bgcrane/bondgraph/equations.py",
        "mass = np.eye(nz) - self._gain @ jb",
        "mass = np.eye(nz) + self._gain @ jb",
        ("tests/test_bondgraph_derivative.py", "-k", "lever or ic_field_and_the_model"),
        "the eliminated inertias' effort taken with the wrong sign of their own acceleration",
    ),
    Mutant(
        "eliminated_time_derivative",
        "bgcrane/bondgraph/equations.py",
        "u = self._inputs_at(x + 1j * COMPLEX_STEP * dx, t + 1j * COMPLEX_STEP * dt)",
        "u = self._inputs_at(x + 1j * COMPLEX_STEP * dx, t + 0j)",
        ("tests/test_bondgraph_derivative.py", "-k", "prescribed_velocity"),
        "the explicit time derivative of an eliminated element's input (a moving source) dropped",
    ),
    Mutant(
        "composite_inertia_shift",
        "bgcrane/rigid/joint_space.py",
        "moved = _mat_add(moved, _mat_add(_cross_gram(p, qh), _cross_gram(qh, p)))",
        "moved = _mat_add(moved, _cross_gram(p, qh))",
        ("tests/test_kernels.py", "-k", "reference and numpy"),
        "the composite inertia moved to the parent without one of its two cross terms",
    ),
    Mutant(
        "ltdl_back_substitution",
        "bgcrane/rigid/joint_space.py",
        "            x[j] = x[j] - h[i][j] * x[i]",
        "            x[j] = x[j] + h[i][j] * x[i]",
        ("tests/test_kernels.py", "-k", "reference and numpy"),
        "the tree's Lᵀ D L solve back-substitutes with the wrong sign",
    ),
    Mutant(
        "floating_root_coupling_sign",
        "bgcrane/rigid/joint_space.py",
        "                out[r][3 + c] = -hx[r][c]",
        "                out[r][3 + c] = hx[r][c]",
        ("tests/test_kernels.py", "-k", "floating_base_kernels and numpy"),
        "the free flyer's mass matrix couples the root's force to its rotation with the wrong sign",
    ),
    Mutant(
        "floating_gravity_frame",
        "bgcrane/rigid/newton_euler.py",
        "acc = _add(acc, _scale(_mat_t_vec(rotation, gravity), -1.0))",
        "acc = _add(acc, _scale(_mat_vec(rotation, gravity), -1.0))",
        ("tests/test_kernels.py", "-k", "floating_base_kernels and numpy"),
        "gravity taken into the free flyer's root axes by R instead of Rᵀ",
    ),
    Mutant(
        "tracer_commutes_minus",
        "bgcrane/numerics/codegen.py",
        'if op in "+*" and right < left:',
        'if op in "+-*" and right < left:',
        ("tests/test_kernels.py::test_kernels_equal_the_reference_on_chains_and_trees[c]",),
        "the tracer swaps the operands of a subtraction as if it commuted",
    ),
    Mutant(
        "rodrigues_unit_diagonal",
        "bgcrane/rigid/newton_euler.py",
        "return 1.0 if abs(a) == 1.0 else c + k * a * a",
        "return 1.0 if abs(a) == 1.0 else c + k * a",
        ("tests/test_kernels.py", "-k", "reference_on_chains and numpy"),
        "the Rodrigues diagonal of an axis off the coordinate axes drops one factor of a",
    ),
    Mutant(
        "base_power_sign",
        "bgcrane/crane/system.py",
        "base_power = np.sum((total_force - wire_wrench) * v0, axis=1)",
        "base_power = np.sum((total_force + wire_wrench) * v0, axis=1)",
        ("tests/test_vessel_crane.py", "-k", "budget"),
        "the deck's power counts the wire's pull on the sheave as the deck's",
    ),
    Mutant(
        "probe_trusts_the_version",
        "validate/engines/probes.py",
        "    matches = tuple(law for law in _PREFERENCE if mismatch[law] <= MATCH_RTOL)\n",
        "    matches = ('slack_damped',)\n",
        ("tests/test_engine_probes.py", "tests/test_rollouts.py", "-k", "probe or slack"),
        "the probe names the pre-4.1 law whatever the engine does",
    ),
    Mutant(
        "criterion_margin_sign",
        "bgcrane/offshore/operability.py",
        'return self.limit - value if self.kind == "max" else value - self.limit',
        'return value - self.limit if self.kind == "max" else value - self.limit',
        ("tests/test_sweep.py", "-k", "margins_verdict"),
        "an operability criterion's margin has the sign of a min limit for a max limit",
    ),
    Mutant(
        "tension_sigma_sum",
        "bgcrane/offshore/vessel_loop.py",
        '"d_sq += d_t * d_t",',
        '"d_sq += d_t * abs(d_t)",',
        ("tests/test_sweep.py", "-k", "reduces_to_what"),
        "the kernel's tension σ sums signed squares (a plausible typo for |d|²)",
    ),
    Mutant(
        "hold_weight_of_shipped_payload",
        "bgcrane/control/lift.py",
        "self._weight = tuple(float(x) for x in plant.mass_kg * plant.gravity_m_s2)",
        "self._weight = tuple(float(x) for x in 20000.0 * plant.gravity_m_s2)",
        ("tests/test_sweep.py", "-k", "hold_compensates"),
        "the hold controller compensates the shipped 20 t whatever the case's payload",
    ),
    Mutant(
        "stats_count_the_start_up",
        "bgcrane/offshore/vessel_loop.py",
        'lines += ["        if k >= k_from:",',
        'lines += ["        if k >= 0:",',
        ("tests/test_sweep.py", "-k", "reduces_to_what"),
        "the vessel kernel's statistics count the start-up the spec leaves out",
    ),
    Mutant(
        "rodas_time_derivative_dropped",
        "bgcrane/numerics/stiff.py",
        "k2[i] = du[i] + h * D2 * ft[i] + (C21 * k1[i]) / h;",
        "k2[i] = du[i] + (C21 * k1[i]) / h;",
        ("tests/test_hydraulic_kernel.py", "-k", "time_dependent_input"),
        "Rodas4P's second stage forgets ∂f/∂t: the method loses its order on a stiff problem "
        "driven by a time-dependent input (as the valve commands drive the oil)",
    ),
    Mutant(
        "derivative_product_rule",
        "bgcrane/numerics/autodiff.py",
        "ders[target] = combine(pa, pb, lambda p, b=b: b * p, lambda p, a=a: a * p)",
        "ders[target] = combine(pa, pb, lambda p, b=b: b * p, lambda p, a=a: p)",
        ("tests/test_hydraulic_kernel.py", "-k", "every_rule or central_differences"),
        "the traced derivative of a product drops a factor: the stiff integrator's Jacobian "
        "is wrong where two states multiply",
    ),
    Mutant(
        "orifice_laminar_exponent",
        "bgcrane/laws/oil.py",
        "/ (drop_pa * drop_pa + laminar_pressure_pa * laminar_pressure_pa) ** 0.25",
        "/ (drop_pa * drop_pa + laminar_pressure_pa * laminar_pressure_pa) ** 0.5",
        ("tests/test_hydraulics.py", "-k", "steady_state"),
        "the orifice law's root is the square, not the fourth: the turbulent flow no longer "
        "grows with √Δp (the open valve's steady state, solved from Bernoulli, disagrees)",
    ),
    Mutant(
        "relief_opens_below_its_setting",
        "bgcrane/hydraulics/parameters.py",
        "opening = ops_for(drop_pa).maximum(drop_pa - crack, 0.0)",
        "opening = ops_for(drop_pa).maximum(drop_pa + crack, 0.0)",
        ("tests/test_hydraulics.py",),
        "the pump's relief valve passes oil below its cracking pressure: the supply line "
        "cannot hold the pressure that holds the crane",
    ),
    Mutant(
        "harness_error_scale",
        "validate/stages/static_check.py",
        "per = flat_d.max(axis=1) / scale",
        "per = flat_d.max(axis=1) / (10.0 * scale)",
        ("tests/test_static_pinocchio.py", "-k", "relative_errors"),
        "the harness divides its errors by ten: every static check would pass a model ten "
        "times worse than it says",
    ),
    Mutant(
        "generic_mass_matrix_couples_branches",
        "bgcrane/rigid/model.py",
        "return _sym_from_upper(g if self._serial else g * self._ancestry)",
        "return _sym_from_upper(g)",
        ("tests/test_random_chains.py", "-k", "random_tree_matches_pinocchio"),
        "the generic mass matrix couples joints on different branches of a tree (S_a · Ic_b S_b "
        "kept where a is no ancestor of b)",
    ),
    Mutant(
        "generic_mass_matrix_body_not_subtree",
        "bgcrane/rigid/model.py",
        "g = kin.S @ np.swapaxes(_mv(kin.composite, kin.S), 1, 2)",
        "g = kin.S @ np.swapaxes(_mv(kin.inertia, kin.S), 1, 2)",
        ("tests/test_random_chains.py", "-k", "random_tree_matches_pinocchio"),
        "the generic mass matrix takes each joint's own body for the composite of its subtree",
    ),
    Mutant(
        "generic_dmass_composite_of_the_shallower",
        "bgcrane/rigid/model.py",
        "c = ic[:, np.maximum(k, idx)]",
        "c = ic[:, idx]",
        ("tests/test_random_chains.py", "-k", "random_tree_matches_pinocchio"),
        "the chain's ∂M/∂q_k moves the composite of body m, not of the deeper of k and m",
    ),
    Mutant(
        "generic_dmass_tree_ancestors_fixed",
        "bgcrane/rigid/model.py",
        "related = ((anc[k] + anc[:, k]) > 0).astype(float)",
        "related = (anc[k] > 0).astype(float)",
        ("tests/test_random_chains.py", "-k", "random_tree_matches_pinocchio"),
        "the tree's ∂M/∂q_k leaves the composites of k's ancestors unmoved by q_k",
    ),
    Mutant(
        "cable_damper_numerator",
        "bgcrane/laws/wire.py",
        "num = ops.where(pull, damper + damper, damper)",
        "num = ops.where(pull, damper, damper)",
        ("tests/test_wire_tension.py",),
        "the smooth cable's lengthening branch has D, not 2D, over √(4S² + D²): the damper "
        "pulls half as hard for small rates",
    ),
    Mutant(
        "cable_shortening_numerator",
        "bgcrane/laws/wire.py",
        "num = ops.where(pull, damper + damper, damper)",
        "num = ops.where(pull, damper + damper, damper + damper)",
        ("tests/test_wire_tension.py",),
        "the smooth cable's shortening branch has 2D over √(S² + D²): a fast-shortening "
        "cable pushes",
    ),
    Mutant(
        "physical_wire_pushes",
        "bgcrane/laws/wire.py",
        "return ops.where(stretch > 0.0, ops.maximum(spring + damper, 0.0), 0.0)",
        "return ops.where(stretch > 0.0, spring + damper, 0.0)",
        ("tests/test_wire_tension.py",),
        "the physical wire, taut and shortening faster than its spring holds, pushes (its "
        "compression branch is not clipped to zero)",
    ),
    Mutant(
        "vessel_mount_centripetal_dropped",
        "bgcrane/sea/vessel.py",
        "a = tuple(xdd[i] + ar[i] + wwr[i] for i in range(3))",
        "a = tuple(xdd[i] + ar[i] for i in range(3))",
        ("tests/test_vessel.py", "-k", "are_the_derivatives"),
        "the crane's mount on the vessel loses the centripetal acceleration ω × (ω × r)",
    ),
    Mutant(
        "counterbalance_pilot_on_the_chamber",
        "bgcrane/hydraulics/parameters.py",
        "pilot = p_a_pa + self.pilot_ratio * p_b_pa - self.cracking_pressure_pa",
        "pilot = self.pilot_ratio * p_a_pa + p_b_pa - self.cracking_pressure_pa",
        ("tests/test_counterbalance.py",),
        "the counterbalance valve's pilot ratio multiplies the load pressure instead of the "
        "rod side's: the valve opens under the load it should hold",
    ),
    Mutant(
        "ahc_estimate_adds_the_stretch",
        "bgcrane/control/ahc.py",
        "z_est = (tip_z - payout) - tension * (1.0 / self.stiffness_n_m)",
        "z_est = (tip_z - payout) + tension * (1.0 / self.stiffness_n_m)",
        ("tests/test_ahc_estimate.py",),
        "the heave compensation's plumb-line estimate adds the load cell's stretch F/k instead "
        "of taking it off",
    ),
    Mutant(
        "ahc_compiled_branch_swapped",
        "bgcrane/control/ahc.py",
        "return ops_for(on).where(on > 0.5, compensating(), holding())",
        "return ops_for(on).where(on > 0.5, holding(), compensating())",
        ("tests/test_ahc.py", "-k", "pure_heave"),
        "the compiled controller's run-time switch holds the winch when the compensation is "
        "on and compensates when it is off",
    ),
    Mutant(
        "harness_compares_magnitudes",
        "validate/stages/static_check.py",
        "flat_d = np.abs(native - reference).reshape(native.shape[0], -1)",
        "flat_d = np.abs(np.abs(native) - np.abs(reference)).reshape(native.shape[0], -1)",
        ("tests/test_harness_compare.py",),
        "the harness compares magnitudes: a quantity with the wrong sign would pass",
    ),
    Mutant(
        "harness_pinocchio_sin_cos_swapped",
        "validate/engines/pinocchio_backend.py",
        "out[iq], out[iq + 1] = np.cos(q[i]), np.sin(q[i])",
        "out[iq], out[iq + 1] = np.sin(q[i]), np.cos(q[i])",
        ("tests/test_harness_compare.py",),
        "the harness gives Pinocchio's continuous joints (sin θ, cos θ): the reference is "
        "evaluated at π/2 − θ",
    ),
    Mutant(
        "harness_mujoco_kinetic_energy_double",
        "validate/engines/mujoco_backend.py",
        'kinetic = 0.5 * np.einsum("ki,ki->k", self.qvel, self.mv)',
        'kinetic = np.einsum("ki,ki->k", self.qvel, self.mv)',
        ("tests/test_harness_compare.py",),
        "the harness reads MuJoCo's kinetic energy as vᵀ M v instead of ½ vᵀ M v",
    ),
    Mutant(
        "harness_mujoco_gravity_energy_sign",
        "validate/engines/mujoco_backend.py",
        'gravity = -np.einsum("kbj,bj->k", self.xipos[:, moving], weight)',
        'gravity = np.einsum("kbj,bj->k", self.xipos[:, moving], weight)',
        ("tests/test_harness_compare.py",),
        "the harness's potential energy from MuJoCo has the wrong sign (V = +Σ m g·c)",
    ),
    Mutant(
        "harness_mujoco_tendon_from_the_wrong_end",
        "validate/engines/mujoco_backend.py",
        "stretch = np.where(length > hi, length - hi, np.where(length < lo, length - lo, 0.0))",
        "stretch = np.where(length > lo, length - lo, np.where(length < lo, length - lo, 0.0))",
        ("tests/test_harness_compare.py",),
        "the harness measures the wire tendon's stretch from the dead band's lower end",
    ),
    Mutant(
        "tolerance_bound_ignores_the_case",
        "validate/results/tolerances.py",
        "round_up(self.margin * self.per_case[case]))",
        "round_up(self.margin * self.measured))",
        ("tests/test_tolerance_bounds.py", "-k", "by_hand"),
        "a scenario with its own measured error is judged by the table's largest instead: a "
        "looser bound than the one it was measured to",
    ),
    Mutant(
        "tolerance_bound_shipped_is_general",
        "validate/results/tolerances.py",
        "        return self.shipped\n",
        "        return self.value\n",
        ("tests/test_tolerance_bounds.py", "-k", "by_hand"),
        "the shipped models are judged by the general bound, not margin × measured",
    ),
    Mutant(
        "triangle_inequality_reversed",
        "bgcrane/rigid/plausibility.py",
        "    if top > 0 and l1 + l2 < l3 - tol:\n",
        "    if top > 0 and l2 + l3 < l1 - tol:\n",
        ("tests/test_plausibility.py", "-k", "triangle or plate or massless or semidefinite"),
        "the triangle inequality tested on the wrong moments (it can then never fail)",
    ),
    Mutant(
        "popoviciu_full_width",
        "bgcrane/rigid/plausibility.py",
        "            ok, 2.0 * sig / np.where(ok, widths, 1.0), np.where(sig > 0, np.inf, 0)\n",
        "            ok, sig / np.where(ok, widths, 1.0), np.where(sig > 0, np.inf, 0)\n",
        ("tests/test_plausibility.py", "-k", "joint or too_large"),
        "a link's spread set against the geometry's whole width, not half of it (Popoviciu)",
    ),
    Mutant(
        "com_hull_nearest_face",
        "bgcrane/rigid/plausibility.py",
        "    return float(np.max(hull.equations[:, :3] @ com + hull.equations[:, 3]))\n",
        "    return float(np.min(hull.equations[:, :3] @ com + hull.equations[:, 3]))\n",
        ("tests/test_plausibility.py", "-k", "shape_frame"),
        "the centre of mass's distance outside the hull taken from the nearest face plane",
    ),
    Mutant(
        "loop_bias_without_centripetal",
        "bgcrane/rigid/loop_kernels.py",
        "        return [*_add(a, _add(_cross(alpha, x), _cross(w, xdot))), *alpha]\n",
        "        return [*_add(a, _cross(alpha, x)), *alpha]\n",
        ("tests/test_loops.py", "-k", "finite_differences or gamma_alone"),
        "the closures' bias acceleration without ω × ẋ: γ = −Ġq̇ wrong whenever the loop moves",
    ),
    Mutant(
        "weld_relpose_identity",
        "bgcrane/io/mjcf.py",
        "                        rel_pose = np.linalg.inv(w1) @ w2\n",
        "                        rel_pose = np.eye(4)\n",
        ("tests/test_loops.py", "-k", "weld"),
        "a weld without relpose holds the bodies' frames together instead of their pose at qpos0",
    ),
    Mutant(
        "softness_bound_at_the_soft_end",
        "validate/stages/loops.py",
        "    bound = SOFTNESS_FACTOR * c1 * s2\n",
        "    bound = SOFTNESS_FACTOR * c1 * s1\n",
        ("tests/test_loops_stage.py", "-k", "wrong_mass"),
        "MuJoCo's error at its stiffest judged against its softer impedance's: a MuJoCo that "
        "converges to another solution passes",
    ),
)


def _copy_repo(dest: Path) -> None:
    """The tracked files of the repository (and the untracked ones not ignored) into dest."""
    out = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=REPO,
        capture_output=True,
        check=True,
    ).stdout
    for rel in filter(None, out.decode().split("\0")):
        src = REPO / rel
        if src.is_file():
            target = dest / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, target)


def _apply(root: Path, m: Mutant) -> None:
    path = root / m.path
    text = path.read_text(encoding="utf-8")
    n = text.count(m.old)
    if n != 1:
        raise SystemExit(f"mutant {m.id}: the text to replace occurs {n} times in {m.path}")
    path.write_text(text.replace(m.old, m.new), encoding="utf-8")


def _pytest(root: Path, args: tuple[str, ...]) -> tuple[bool, str, float]:
    """Run pytest in ``root`` on ``args``; (passed, first failing test, seconds)."""
    env = dict(os.environ, PYTHONPATH=str(root), PYTHONDONTWRITEBYTECODE="1")
    # One kernel cache and run cache for every run (tests/conftest.py honours these): keyed
    # by their source and inputs, so a mutant's changed kernel or run gets its own entry and
    # the unchanged ones are compiled once, not once per mutant.
    env.setdefault("BGCRANE_TEST_KERNEL_CACHE", str(root.parent / "kernel-cache"))
    env.setdefault("BGCRANE_TEST_RUN_CACHE", str(root.parent / "run-cache"))
    # Its own temporary root, made here: pytest empties a --basetemp as its session starts,
    # so two runs given the same one (a baseline and a mutant at once) delete each other's
    # folders, and without one it would delete other sessions' under /tmp/pytest-of-USER.
    basetemp = tempfile.mkdtemp(prefix=".pytest-", dir=root.parent)
    start = time.perf_counter()
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-x",
            "-q",
            "-rf",
            "-p",
            "no:cacheprovider",
            f"--basetemp={basetemp}",
            *args,
        ],
        cwd=root,
        env=env,
        capture_output=True,
        text=True,
    )
    seconds = time.perf_counter() - start
    shutil.rmtree(basetemp, ignore_errors=True)
    failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", proc.stdout, re.M)
    return proc.returncode == 0, (failed[0] if failed else proc.stdout[-300:]), seconds


def _imports_from(root: Path) -> str:
    env = dict(os.environ, PYTHONPATH=str(root))
    return subprocess.run(
        [sys.executable, "-c", "import bgcrane, validate; print(bgcrane.__file__)"],
        cwd=root,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", default=None, help="run these mutant ids only")
    parser.add_argument("--list", action="store_true", help="list the mutants and exit")
    parser.add_argument(
        "--jobs",
        type=int,
        default=2,
        help="mutants (and baselines) run at once (default 2, the cores CI has; each run has "
        "its own temporary root, and the caches are written whole or not at all)",
    )
    args = parser.parse_args(argv)
    chosen = [m for m in MUTANTS if args.only is None or m.id in args.only]
    if args.list:
        for m in chosen:
            print(f"{m.id:38s} {m.path}: {m.what}")
        return 0
    if args.only and len(chosen) != len(args.only):
        unknown = set(args.only) - {m.id for m in MUTANTS}
        print(f"unknown mutant ids: {sorted(unknown)}", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="bgcrane-mutants-") as tmp:
        base = Path(tmp) / "base"
        _copy_repo(base)
        where = _imports_from(base)
        if not where.startswith(str(base)):
            print(f"the copy does not import itself (bgcrane from {where})", file=sys.stderr)
            return 2
        from concurrent.futures import ThreadPoolExecutor

        workers = max(1, min(args.jobs, len(chosen)))
        # The unmutated code must pass every selection, or a "kill" would mean nothing (each
        # selection once, however many mutants share it).
        selections = list(dict.fromkeys(m.tests for m in chosen))
        with ThreadPoolExecutor(workers) as pool:
            for args_, (ok, first, seconds) in zip(
                selections, pool.map(lambda a: _pytest(base, a), selections), strict=True
            ):
                if not ok:
                    print(f"baseline fails ({' '.join(args_)}): {first}", file=sys.stderr)
                    return 2
                print(f"baseline passes  {' '.join(args_)}  ({seconds:.0f} s)", flush=True)

        def one(m: Mutant) -> tuple[Mutant, bool, str, float]:
            root = Path(tmp) / m.id
            shutil.copytree(base, root)
            _apply(root, m)
            try:
                return (m, *_pytest(root, m.tests))
            finally:
                shutil.rmtree(root, ignore_errors=True)

        killed = 0
        with ThreadPoolExecutor(workers) as pool:
            for m, ok, first, seconds in pool.map(one, chosen):
                verdict = "SURVIVED" if ok else "killed  "
                killed += not ok
                by = "" if ok else f" by {first}"
                print(f"{verdict} {m.id}: {m.what}{by} ({seconds:.0f} s)", flush=True)
    print(f"{killed} killed of {len(chosen)}")
    return 0 if killed == len(chosen) else 1


if __name__ == "__main__":
    sys.exit(main())
