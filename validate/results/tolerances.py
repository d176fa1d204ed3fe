"""Every tolerance the harness applies, in one table, each derived and with its derivation.

Each row has two bounds:

* ``value``: the bound for a model the harness has never seen (``validate --urdf``): a
  round-off or truncation estimate that holds for any well-conditioned model.
* ``shipped``: the bound for the shipped models, which the report applies to them and the
  test suite asserts. It is derived from the largest error measured over seeds 0-2, both
  integrators and both engine ranges CI tests (mujoco 4.0.0 and 4.1.0-4.2.0, pin 4.0.0 and 4.1.0),
  times a stated margin, rounded up to two significant digits: ×100 where the error is
  round-off (it moves with the platform's last bits), ×10 where it is an integrator's
  truncation error (deterministic arithmetic, the same on every platform up to round-off).
  A row may hold per-case measurements (the energy budget of each scenario): each case gets
  its own bound.

``basis`` says which derivation sets ``value``: ``'round-off'`` (ε × the number of operations
× a condition number), ``'order'`` (the method's error order at this step) or ``'measured'``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = ["TOLERANCES", "Tolerance", "round_up", "tolerance"]

#: Where the measurements come from (the README's commands, run for each engine range).
MEASURED_BY = (
    "validate --model all --seed S --no-audit --json F, S = 0, 1, 2, and with --integrator "
    "euler, on mujoco 4.0.0 + pin 4.0.0 and mujoco 4.1.0 + pin 4.1.0 (2026-12-16)"
)


def round_up(x: float) -> float:
    """x rounded up to two significant digits (2.013e-7 → 2.1e-7; 1.14 → 1.2; 1e-7 stays)."""
    if x <= 0.0:
        return 0.0
    e = math.floor(math.log10(x)) - 1
    d = math.ceil(x / 10.0**e - 1e-9)
    return float(f"{d}e{e}")


@dataclass(frozen=True)
class Tolerance:
    """A tolerance and why it has that size.

    Attributes:
        value: the general bound (relative unless the reason says otherwise).
        reason: the derivation, one or two sentences a reviewer can check.
        basis: ``'round-off'``, ``'order'`` or ``'measured'``: what sets ``value``.
        measured: the largest error seen on the shipped models (see :data:`MEASURED_BY`).
        margin: the factor between ``measured`` and the shipped bound.
        per_case: measured errors by case (scenario name), each bounded on its own.
        offset: added to margin × measured after the rounding: a ratio that should be 1 has
            ``offset = 1`` and ``measured`` its largest deviation from 1, so that its shipped
            bound is 1 + margin × deviation (two significant digits of the ratio itself could
            not hold a deviation below 0.1).
    """

    value: float
    reason: str
    basis: str
    measured: float
    margin: float = 100.0
    per_case: dict[str, float] = field(default_factory=dict)
    offset: float = 0.0

    @property
    def shipped(self) -> float:
        """The bound for the shipped models: offset + margin × measured (rounded up), at most
        value."""
        return min(self.value, self.offset + round_up(self.margin * self.measured))

    @property
    def why(self) -> str:
        """The reason and the shipped bound's derivation, for the report."""
        each = ", ".join(f"{k} {self.bound(True, k):.2g}" for k in self.per_case)
        cases = f"; each scenario its own: {each}" if self.per_case else ""
        if self.offset:
            derivation = (
                f"{self.offset:g} + {self.margin:g} × the largest measured deviation "
                f"{self.measured:.3g}, rounded up: {self.shipped:.12g}"
            )
        else:
            derivation = (
                f"{self.margin:g} × the largest measured {self.measured:.3g}, rounded up: "
                f"{self.shipped:.2g}"
            )
        return (
            f"{self.reason} General bound {self.value:.2g} ({self.basis}); shipped models: "
            f"{derivation}{cases}."
        )

    def bound(self, shipped: bool, case: str | None = None) -> float:
        """The bound to apply: the shipped one (of ``case`` if it has its own) or ``value``."""
        if not shipped:
            return self.value
        if case is not None and case in self.per_case:
            return min(self.value, self.offset + round_up(self.margin * self.per_case[case]))
        return self.shipped


TOLERANCES: dict[str, Tolerance] = {
    "loop_reading": Tolerance(
        1e-12,
        "The three readings of an MJCF with closures (bgcrane's, Pinocchio's parser's, MuJoCo's "
        "compiler's) at qpos = 0: joint axes and anchors [m], masses and inertias relative, "
        "the closures' anchors [m]. All compose the same 17-digit numbers in another order: "
        "round-off of a few products (the engines agree to 4e-17, tests/test_loop_engines.py); "
        "1e-12 is four orders above it and far below any modelling difference.",
        "round-off",
        1.78e-15,  # the crane with cylinder bodies, seed 0 (benchmarks <= 3.7e-16)
    ),
    "loop_dynamics": Tolerance(
        1e-9,
        "q̈ and the closures' joint-space forces Gᵀλ, bgcrane.rigid.loops against Pinocchio's "
        "constraintDynamics at random consistent states, relative to the largest entry: two "
        "round-off solves of the same index-1 equations (Pinocchio's proximal within 2.6e-13 "
        "of the exact min-norm KKT, tests/test_loop_engines.py), times M's condition (up to "
        "1e4 on the benchmarks, 1e6 on the crane with its 1.5-t rods beside a 9-t boom).",
        "round-off",
        3.92e-13,  # the crane with cylinder bodies' q̈, seed 0 (Andrews 1.4e-14)
    ),
    "static": Tolerance(
        1e-10,
        "Relative to the reference's largest norm over the samples. Both sides evaluate sums "
        "of ~n² products in double precision, so round-off is ~n² ε ≈ 1e-15 for n = 3, times "
        "cond(M) (≤ 200 on the shipped models) for aba: measured ≤ 1.1e-14. A user's robot "
        "(up to 64 joints, cond(M) up to ~1e5) stays below 1e-10; beyond, aba and the rnea∘aba "
        "round trip take 4 n ε cond(M) (validate.stages.static_check.conditioned).",
        "round-off",
        1.04e-14,
    ),
    "closed_form": Tolerance(
        1e-10,
        "Closed form against the generic builder: two exact expressions of the same "
        "Lagrangian, differing by round-off of a few dozen operations (~1e-15).",
        "round-off",
        2.83e-15,
    ),
    "skew": Tolerance(
        1e-7,
        "|(Ṁ - 2C) + (Ṁ - 2C)ᵀ| / (|M| |q̇|) with Ṁ from an independent central difference "
        "of M along q̇ (step h = 1e-5 rad): truncation h² |M'''| / 6 ~ 1e-10 plus round-off "
        "ε/h ~ 1e-11; a wrong C term is O(1).",
        "order",
        4.0e-10,
        margin=10.0,
    ),
    "rnea_aba": Tolerance(
        1e-10,
        "|rnea_pinocchio(q, v, aba_native(q, v, τ)) − τ| / |τ|: the native forward dynamics "
        "through Pinocchio's inverse dynamics; a solve with cond(M) < 1e6 loses at most "
        "~1e-10 relative, the shipped models (cond ≤ 200) ~1e-14.",
        "round-off",
        1.1e-14,
    ),
    "moving_base": Tolerance(
        1e-10,
        "Joint efforts and accelerations on a moving root (bgcrane.BaseState) against "
        "Pinocchio's free flyer with the root's motion prescribed, relative to the "
        "reference's largest value: Newton-Euler both, ~n² products each, round-off "
        "(measured 2.6e-15 on the shipped models at random joint and root states).",
        "round-off",
        2.61e-15,
    ),
    "vessel_trajectory": Tolerance(
        1e-10,
        "Max joint-angle difference [rad] of the crane on a moving vessel, native Newton-Euler "
        "in the root frame against MuJoCo's mass matrix and forces on the prescribed vessel "
        "motion, the same RK4 stages: round-off of the closed-loop lift (measured "
        "6.7e-16 rad over 6 s).",
        "round-off",
        6.7e-16,
    ),
    "vessel_payload": Tolerance(
        1e-8,
        "Max payload-centre distance [m] in the same runs: the lift's round-off over ~25 m of "
        "lever arm (measured 1.1e-14 m).",
        "round-off",
        1.07e-14,
    ),
    "vessel_table": Tolerance(
        1e-5,
        "Largest difference of the tabulated deck accelerations (quintic Hermite splines at "
        "0.05 s knots, bgcrane.sea.vessel.MotionTable) from the irregular sea's sum of 400 "
        "components, relative to the largest degree of freedom: interpolation error, O(h⁴) "
        "(measured 1.2e-7 at Hs 2.5 m, Tp 8 s; positions 1.6e-11, velocities 5.8e-10).",
        "interpolation",
        1.2e-7,
    ),
    "vessel_budget": Tolerance(
        1e-5,
        "max |E − E₀ − W_act − W_base + W_diss| / energy scale on the vessel, RK4 at 1e-3 s: "
        "W_base by the trapezoid rule within each held-control step, second order "
        "(measured 9.2e-8 at dt 1e-3 s, 2.3e-8 at dt/2); a missing or wrong base term is "
        "O(1).",
        "order",
        9.2e-8,
        margin=10.0,
    ),
    "geometry": Tolerance(
        1e-12,
        "MJCF against URDF (masses, world COM, inertia, joint axes and anchors, mj_fullM), "
        "relative: MuJoCo composes a few rotations, so agreement is a few ulps (~1e-15).",
        "round-off",
        2.5e-15,
    ),
    "cylinder": Tolerance(
        1e-10,
        "Cylinder moment arms [m]: native T(θ) against MuJoCo's actuator moment and against "
        "the 3D form, a few trigonometric operations each (round-off ~1e-15 m).",
        "round-off",
        3.33e-15,
    ),
    "virtual_work": Tolerance(
        1e-8,
        "T = dL/dθ [m] with dL/dθ from a central difference (step 1e-5 rad): truncation "
        "~1e-10 m, round-off ~1e-11 m.",
        "order",
        2.22e-10,
        margin=10.0,
    ),
    "trajectory": Tolerance(
        1e-8,
        "Max joint-angle difference [rad] between native and MuJoCo, same integrator and "
        "step: the same stage evaluations of the same equations, so round-off (~1e-16 per "
        "step) amplified by the motion's sensitivity over 10^4 steps; a user's chain gets "
        "1e-8 rad. Any change to a model term shows above 1e-10 rad.",
        "round-off",
        4.26e-14,
    ),
    "trajectory_lift": Tolerance(
        1e-10,
        "Max joint-angle difference [rad] in the closed-loop crane runs (lift, slack wire): "
        "the PD loop contracts differences, so only round-off accumulates.",
        "round-off",
        1.78e-15,
    ),
    "payload": Tolerance(
        1e-8,
        "Max distance [m] between the native and MuJoCo payload centres: ~25 m of lever arm "
        "times the joints' round-off, plus the wire's (its stretch is a difference of two "
        "~15 m lengths).",
        "round-off",
        1.59e-14,
    ),
    "trajectory_random": Tolerance(
        1e-8,
        "Max joint-angle difference [rad] of open-loop crane rollouts with wire and payload "
        "from random states (tests, benchmarks: 10 s at 1 ms, RK4, half the wires slack): "
        "the stiff wire's snaps amplify round-off more than a scenario's smooth motion "
        "(measured 1.05e-11 rad over 4 states, ~1e-9 over 256 in the benchmark).",
        "round-off",
        1.05e-11,
    ),
    "payload_random": Tolerance(
        1e-8,
        "Max payload-centre distance [m] in the same random open-loop rollouts (measured "
        "1.34e-11 m over 4 states).",
        "round-off",
        1.34e-11,
    ),
    "energy_drift": Tolerance(
        1e-6,
        "max |E(t) − E(0)| / max T over 10 s of an undamped, unactuated run with RK4 at "
        "dt = 1e-3 s: RK4's energy error is O((ω dt)⁴) per unit time, ~1e-12 for these "
        "motions (ω ≲ 5 rad/s).",
        "order",
        7.36e-13,
        margin=10.0,
    ),
    "momentum": Tolerance(
        1e-10,
        "Free flight without gravity, 1 s at RK4 dt 1e-3 s: max |h(t) − h(0)| / max |h(0)| of "
        "the world spatial momentum, on each side's own states. The equations conserve it "
        "exactly; RK4's truncation of it is O(dt⁴) with a small constant (measured on solo12: "
        "8.0e-14 at dt 2e-3, 2.8e-15 at 1e-3, 8.3e-15 at 5e-4, the round-off floor of ~10³ "
        "steps), so a faster-turning robot may take a few orders more, while a missing "
        "Coriolis or gyroscopic term shows at O(1).",
        "order",
        2.2e-14,
        margin=10.0,
    ),
    "com_fall": Tolerance(
        1e-9,
        "Free fall, 1 s at RK4 dt 1e-3 s: max |c(t) − (c₀ + ċ₀ t + ½ g t²)| / (½ g T²) of the "
        "centre of mass on each side's states: the weight is the only external force, so "
        "the COM is ballistic whatever the joints do. RK4 in bgcrane's coordinates (the "
        "root's velocity in local axes) truncates it at O(dt⁴) (solo12: 1.6e-12 at dt 2e-3, "
        "1.0e-13 at 1e-3, 6.1e-15 at 5e-4); MuJoCo's world-axes linear velocity keeps it "
        "near round-off (1.8e-15 at 1e-3). A missing gravity term is O(1).",
        "order",
        1.0e-13,
        margin=10.0,
    ),
    "drift_ratio": Tolerance(
        10.0,
        "Native energy drift divided by MuJoCo's on the same scenario, integrator and step: "
        "the same method on the same equations drifts alike (ratio 0.9986 to 1 measured), "
        "so the shipped bound is 1 + 100 × the largest deviation, 1.14 → 1.2; above it the "
        "native integrator is worse than MuJoCo's.",
        "measured",
        1.14,
        margin=1.0,
    ),
    "budget_ratio": Tolerance(
        10.0,
        "Native energy-budget residual divided by MuJoCo's, same scenario, integrator and step "
        "(Euler, whose residual is first order and large by nature: 1e-4 to 7e-3 of the energy "
        "scale): the same method on the same equations leaves the same residual, so the ratio "
        "is 1 but for the two sides' round-off in the energies (~1e-15 of the scale) over the "
        "residual. Measured with --integrator euler on every damped or actuated scenario "
        "(mujoco 4.2.0, pin 4.1.0): 1 + 6.7e-15 (pendulum_torque) at most, 1 − 7.4e-11 "
        "(crane_lift) the largest deviation; so the shipped bound is 1 + 100 × that deviation "
        "(round-off's margin). Above it the native run closes its budget worse than MuJoCo's.",
        "measured",
        7.4e-11,
        margin=100.0,
        offset=1.0,
    ),
    "reference_drift": Tolerance(
        1e-9,
        "Energy drift of the adaptive DOP853 reference (rtol = atol = 1e-12) relative to the "
        "largest kinetic energy: the local tolerance times the number of accepted steps.",
        "order",
        8.97e-12,
        margin=10.0,
    ),
    "budget": Tolerance(
        1e-6,
        "max |E(t) − E(0) − W_act(t) + W_diss(t)| / energy scale with RK4 at 1e-3 s: zero for "
        "the exact solution of the held-control system, so RK4's truncation O((ω dt)⁴) plus "
        "Simpson's O(dt⁴) on W_diss, per scenario (the crane's wire, ω ≈ 14 rad/s, dominates "
        "the lift).",
        "order",
        2.013e-8,
        margin=10.0,
        per_case={
            "pendulum_damped": 8.93e-12,
            "pendulum_torque": 9.18e-13,
            "arm_damped": 3.14e-11,
            "crane_lift": 2.013e-8,
        },
    ),
    "budget_recorded": Tolerance(
        1e-4,
        "The energy budget of crane_hydraulic_lift: its efforts, recorded from the oil every "
        "1 ms and held over each step, jump at every step, so the wire damper's power has a "
        "kink at every sample and Simpson's rule on it is O(dt²), not O(dt⁴) (measured "
        "2.52 J, 0.628 J, 0.157 J at dt = 1, 0.5, 0.25 ms: a ratio of 4.0 per halving; "
        "2.3e-6 of the energy scale at 1 ms).",
        "order",
        2.32e-6,
        margin=10.0,
    ),
    "bond_graph_rollout": Tolerance(
        1e-10,
        "A seed bond graph's own RK4 path against MuJoCo's RK4 at the same step, joint angles "
        "[rad], where the graph's state is a constant linear map of MuJoCo's (qpos, qvel) "
        "(Fig. 10's (p_J, φ), the pendulum's (θ, J θ̇)): RK4 commutes with such maps, so only "
        "round-off over 500 steps separates them (measured 8.3e-16 with Fig. 10's derivative "
        "causality eliminated, 2.2e-16 pendulum).",
        "round-off",
        8.33e-16,
    ),
    "bond_graph_truncation": Tolerance(
        1e-8,
        "An IC-field graph's RK4 path (state θ, p = M(θ) θ̇) against a path whose state is "
        "linear in (θ, θ̇) (MuJoCo's, Fig. 10's), joint angles [rad] over 0.5 s at 1 ms: p is "
        "not a linear map of θ̇, so the two RK4 paths differ by RK4's truncation, O(dt⁴) "
        "(measured 1.98e-12 arm, 1.09e-13 crane; their ratio at dt/2 is checked to be 16).",
        "order",
        1.982e-12,
        margin=10.0,
    ),
    "bond_graph_order": Tolerance(
        0.5,
        "The order log2(gap(dt) / gap(dt/2)) of the gap in bond_graph_truncation, against RK4's "
        "4 (absolute): asymptotically 4 exactly; measured 4.02 arm and 4.21 crane at dt = 1 "
        "ms, where the next term still shows. A modelling difference would not shrink with the "
        "step (order ≈ 0).",
        "order",
        0.213,
        margin=10.0,
    ),
    "bond_graph_rhs": Tolerance(
        1e-12,
        "The Fig. 10 graph's momentum rates (derivative causality eliminated) against the "
        "IC-field graph's (Fig. 11), ṗ vs M q̈ + Ṁ q̇, along Fig. 10's path, relative to the "
        "largest: a 4×4 solve of the eliminated inertias' mass matrix and complex-step products "
        "against M⁻¹-free sums, so round-off (measured 9.8e-15).",
        "round-off",
        9.79e-15,
    ),
    "hydraulic_graph": Tolerance(
        1e-12,
        "The hydraulic bond graph's state equations against the circuit's node-by-node "
        "equations (bgcrane.hydraulics.circuit.Circuit), relative: the same laws summed in another "
        "order, so round-off; the crane's joints compared as ṗ against M q̈ + Ṁ θ̇, relative "
        "to the larger term (measured 1.3e-15 oil, 3.9e-15 joints).",
        "round-off",
        3.9e-15,
    ),
    "hydraulic_power": Tolerance(
        1e-12,
        "The circuit's power balance at one instant, pump = losses + d/dt(oil) + d/dt(end "
        "stops) + tank + into the crane, over its largest term: every flow counted once "
        "leaving a node and once entering one, so round-off of ~40 terms (measured 4.3e-16).",
        "round-off",
        4.3e-16,
    ),
    "hydraulic_energy_rate": Tolerance(
        1e-6,
        "The oil's energy rate (Σ p̃ ẋ − p dV/dt) against central differences of its energy "
        "function E = β(V ln(V/x) − V + x) along the motion (step 1e-6 s), over the balance's "
        "largest term: the differences' truncation (measured 7.7e-8).",
        "order",
        7.7e-8,
        margin=10.0,
    ),
    "hydraulic_energy": Tolerance(
        1e-6,
        "The energy balance over crane_hydraulic_lift, |ΔE − (W_pump − W_loss − W_tank)| over "
        "the pump's work, with the works integrated beside the state by Radau at rtol 1e-7: "
        "the integrator's tolerance times the energy's turnover (measured 4.8e-8).",
        "order",
        4.79e-8,
        margin=10.0,
    ),
    "hydraulic_omega": Tolerance(
        1e-6,
        "ω_h = √((β/m)(A_A²/V_A + A_B²/V_B)) of a locked cylinder against the eigenvalues of "
        "the linearised bench (central differences, steps 1e-7 of each state's scale), "
        "relative: the differences' round-off over a stiff Jacobian (measured 5.6e-10).",
        "round-off",
        5.6e-10,
    ),
    "hydraulic_steady": Tolerance(
        1e-4,
        "The open-valve bench after 7 s against its steady state solved from the orifice law, "
        "the areas, the pump's flow and the force balance, relative: what is left of the "
        "start's oscillation (measured 1.6e-8; 7e-5 after 4 s).",
        "measured",
        1.6e-8,
    ),
    "hydraulic_replay": Tolerance(
        1e-2,
        "The crane driven by the oil's recorded efforts, held over each 1 ms step, against "
        "the hydraulic run [rad]: the hold is first order in the step (the efforts change "
        "within it), so ~dt × the joints' sensitivity to the efforts' change (measured "
        "1.07e-4 rad, and about half at 0.5 ms).",
        "order",
        1.07e-4,
        margin=10.0,
    ),
    "budget_slack": Tolerance(
        1e-3,
        "The energy budget when the wire goes slack and snaps taut: a smooth law (cable) or a "
        "continuous one (slack-damped) has a kink at l = l0 that RK4 steps across, so those "
        "steps are first order: ~c l̇ Δl per crossing (measured 2.9e-5 cable, 6.9e-5 "
        "slack-damped).",
        "order",
        6.91e-5,
        margin=10.0,
    ),
    "budget_physical": Tolerance(
        1e-2,
        "The physical wire's budget in the slack-wire run: its tension jumps from 0 to c l̇ when "
        "it goes taut moving (the damper acts at once), a discontinuity RK4 and Simpson's rule "
        "step across with an error of at most one step's dissipation jump, c l̇² dt, per "
        "snap (c l̇² dt / scale = 1e-2 here; measured 1.57e-3, and 7.2e-4 at dt/4).",
        "order",
        1.572e-3,
        margin=10.0,
    ),
}


def tolerance(name: str) -> Tolerance:
    """The tolerance called ``name`` (a key of :data:`TOLERANCES`)."""
    return TOLERANCES[name]
