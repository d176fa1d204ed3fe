"""The seed's bond graphs simulated from their own state equations and judged by MuJoCo.

Each graph below is assembled by :func:`bgcrane.bondgraph.assemble` (the Fig. 10 arm with its
translational inertias, in derivative causality, eliminated), rolled out by
:meth:`~bgcrane.bondgraph.StateEquations.simulate` (classical RK4) over the first
:data:`WINDOW_S` of a scenario with the scenario's joint friction, and compared with MuJoCo's
RK4 at the same step.

Two kinds of state meet here. Fig. 10's state (p_J1, φ1, p_J2, φ2), and the pendulum's
IC-field state (θ, p = J θ̇), are constant linear maps of MuJoCo's (qpos, qvel); RK4 commutes
with such maps, so the two paths agree to round-off. An IC-field state (θ, p = M(θ) θ̇) with a
configuration-dependent M is not a linear map of it: the two RK4 paths then differ by RK4's
truncation, which halving the step must shrink 16-fold (order 4) — that, not a bound alone,
shows the gap is the integrator's and not the model's. The plain arm is also compared with
the IC-field arm (Fig. 11) state by state along its path: the seed's two representations of
the arm are one machine.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["DT_S", "RUNS", "WINDOW_S", "GraphRun", "simulate_graphs"]

#: The window of each scenario the graphs are rolled out over [s], and their RK4 step [s].
WINDOW_S = 0.5
DT_S = 1e-3


def _ic_state(model: Any, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.r_[q, model.mass_matrix(q[None])[0] @ v]


def _ic_angles(model: Any, xs: np.ndarray) -> np.ndarray:
    return xs[:, : model.dof]


def _plain_inertias(model: Any) -> tuple[float, float]:
    return tuple(float(b.inertia_com[1, 1]) for b in model.chain.bodies)


def plain_arm_state(model: Any, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Fig. 10's state (p_J1, φ1, p_J2, φ2) of the arm's joint state (θ, θ̇) (2,) each: both
    joints about −y, θ2 relative, so φ1 = θ1, φ2 = θ1 + θ2 and p_Ji = J_i ω_i, J_i the body's
    inertia about its centre of mass [kg m²]."""
    j1, j2 = _plain_inertias(model)
    return np.array([j1 * v[0], q[0], j2 * (v[0] + v[1]), q[0] + q[1]])


def plain_arm_joints(model: Any, xs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles and rates (k, 2) each of Fig. 10 states (k, 4)."""
    j1, j2 = _plain_inertias(model)
    w1, w2 = xs[:, 0] / j1, xs[:, 2] / j2
    return np.c_[xs[:, 1], xs[:, 3] - xs[:, 1]], np.c_[w1, w2 - w1]


@dataclass(frozen=True)
class GraphRun:
    """How one seed graph is simulated.

    Attributes:
        scenario: the scenario whose start (q0, v0), friction and window it runs.
        build: (model, scenario) -> the graph.
        state: (model, q, v) -> the graph's state.
        angles: (model, states (k, n_states)) -> joint angles (k, dof) [rad].
        linear: the graph's state is a constant linear map of (q, v) (round-off agreement
            with MuJoCo expected), else RK4's truncation (order 4) is.
        inputs: the graph's inputs, held at these values (zero joint torques).
    """

    scenario: str
    build: Callable[[Any, Any], Any]
    state: Callable[[Any, np.ndarray, np.ndarray], np.ndarray]
    angles: Callable[[Any, np.ndarray], np.ndarray]
    linear: bool
    inputs: Callable[[Any], dict] = lambda model: {}


def _runs() -> dict[str, GraphRun]:
    from bgcrane.bondgraph import arm_ic, arm_plain, crane_ic, pendulum_ic

    def tau(model):
        return {"tau": np.zeros(model.dof)}

    return {
        "pendulum_ic": GraphRun(
            "pendulum_damped",
            lambda m, s: pendulum_ic(m, joint_damping_n_m_s=s.damping_n_m_s),
            _ic_state,
            _ic_angles,
            linear=True,  # one joint: p = J θ̇ with J constant
        ),
        "arm_plain": GraphRun(
            "arm_damped",
            lambda m, s: arm_plain(m, joint_damping_n_m_s=s.damping_n_m_s),
            plain_arm_state,
            lambda m, xs: plain_arm_joints(m, xs)[0],
            linear=True,
        ),
        "arm_ic": GraphRun(
            "arm_damped",
            lambda m, s: arm_ic(m, joint_damping_n_m_s=s.damping_n_m_s),
            _ic_state,
            _ic_angles,
            linear=False,
            inputs=tau,
        ),
        "crane_ic": GraphRun(
            "crane_free",
            lambda m, s: crane_ic(m),
            _ic_state,
            _ic_angles,
            linear=False,
            inputs=tau,
        ),
    }


#: Graph name -> how it is simulated; the seed graphs not listed (actuated, with the wire, on
#: the vessel) are checked against their direct Lagrange forms in the test suite instead.
RUNS: dict[str, GraphRun] = _runs()


def _rollout(model: Any, run: GraphRun, dt: float) -> tuple[Any, np.ndarray]:
    """The graph's equations and its RK4 states (k + 1, n_states) over the window."""
    from bgcrane.bondgraph import assemble
    from bgcrane.scenarios import get_scenario

    s = get_scenario(run.scenario)
    eq = assemble(run.build(model, s))
    x0 = run.state(model, np.array(s.q0), np.array(s.v0))
    _, xs = eq.simulate(x0, t_final_s=WINDOW_S, dt_s=dt, u=run.inputs(model))
    return eq, xs


def _mujoco(scenario: str, dt: float) -> np.ndarray:
    from bgcrane.scenarios import get_scenario

    from .rollouts import run_mujoco

    s = dataclasses.replace(get_scenario(scenario), duration_s=WINDOW_S)
    return run_mujoco(s, dt=dt)["q"]


def _plain_vs_ic_field(model: Any, plain_eq: Any, xs: np.ndarray, ic: Any) -> float:
    """Largest relative gap between Fig. 10's and Fig. 11's momentum rates along Fig. 10's
    path xs (every 25th state): ṗ of the IC-field graph ``ic`` against M q̈ + Ṁ q̇ from
    Fig. 10's ẋ."""
    worst = 0.0
    for x in xs[::25]:
        (q,), (v,) = plain_arm_joints(model, x[None])
        qdd = plain_arm_joints(model, plain_eq.rhs(x)[None])[1][0]  # (ṗ_J / J) → q̈
        m = model.mass_matrix(q[None])[0]
        mdot = np.einsum("kij,k->ij", model.mass_matrix_derivative(q[None])[0], v)
        pd = ic.rhs(_ic_state(model, q, v), {"tau": np.zeros(2)})[2:]
        worst = max(worst, float(np.max(np.abs(m @ qdd + mdot @ v - pd)) / np.max(np.abs(pd))))
    return worst


def simulate_graphs(model_name: str, model: Any) -> dict[str, dict]:
    """Simulate the listed seed graphs of a shipped model and measure their agreement.

    Returns:
        graph name -> {``scenario``, ``duration_s``, ``dt_s``, ``integrator`` ('rk4'),
        ``eliminated`` (elements in derivative causality, eliminated), ``derivative_method``,
        ``mujoco_rad`` (largest joint-angle gap to MuJoCo's RK4 over the window), and for a
        state that is not a linear map of MuJoCo's ``mujoco_half_step_rad`` (the same at
        dt/2) and ``order`` (log2 of their ratio); the plain arm adds ``ic_field_rad`` (its
        path against the IC-field graph's) and ``ic_field_rhs_rel`` (momentum rates against
        the IC-field's along its path, relative)}.
    """
    from bgcrane.scenarios import get_scenario

    out: dict[str, dict] = {}
    paths: dict[str, tuple[Any, np.ndarray]] = {}
    for name, run in RUNS.items():
        if get_scenario(run.scenario).model != model_name:
            continue
        eq, xs = _rollout(model, run, DT_S)
        gap = float(np.max(np.abs(run.angles(model, xs) - _mujoco(run.scenario, DT_S))))
        rep = eq.report()
        res = {
            "scenario": run.scenario,
            "duration_s": WINDOW_S,
            "dt_s": DT_S,
            "integrator": "rk4",
            "eliminated": rep["eliminated"],
            "derivative_method": rep["derivative_method"],
            "mujoco_rad": gap,
        }
        if not run.linear:
            _, xs2 = _rollout(model, run, DT_S / 2)
            half = float(np.max(np.abs(run.angles(model, xs2) - _mujoco(run.scenario, DT_S / 2))))
            res["mujoco_half_step_rad"] = half
            res["order"] = float(np.log2(gap / half)) if half > 0 else float("inf")
        out[name] = res
        paths[name] = (eq, xs)
    if "arm_plain" in out and "arm_ic" in out:
        plain_eq, xs = paths["arm_plain"]
        ic_eq, xs_ic = paths["arm_ic"]
        q_plain = RUNS["arm_plain"].angles(model, xs)
        out["arm_plain"]["ic_field_rad"] = float(np.max(np.abs(q_plain - xs_ic[:, :2])))
        out["arm_plain"]["ic_field_rhs_rel"] = _plain_vs_ic_field(model, plain_eq, xs, ic_eq)
    return out
