"""The seed's bond graphs simulated from their own state equations and judged by MuJoCo.

Each graph below is assembled by :func:`bgcrane.bondgraph.assemble` (the Fig. 10 arm with its
translational inertias, in derivative causality, eliminated), traced into a compiled kernel
(:meth:`~bgcrane.bondgraph.StateEquations.compiled`: the same element equations, straight-line
code), rolled out by its classical RK4 (the semantics of
:meth:`~bgcrane.bondgraph.StateEquations.simulate`) over the first :data:`WINDOW_S` of a
scenario with the scenario's joint friction, and compared with MuJoCo's RK4 at the same step.
The compiled rates are compared with the Python assembly's at states of the run (round-off:
the table's column "compiled vs Python").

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
from pathlib import Path
from typing import Any

import numpy as np

from bgcrane.bondgraph import assemble
from bgcrane.graphs import (
    BASE_GRAPHS_BY_MODEL,
    arm_ic,
    arm_plain,
    crane_ic,
    pendulum_ic,
    save_diagrams,
    summaries,
)
from bgcrane.scenarios import get_scenario, vessel_regular_motion

from ..report.html import Figure, Paragraph, Section, Table
from ..results.model_run import CheckResult, ModelRun, RunOptions
from ..results.tolerances import tolerance
from .scenario_runs import run_mujoco

__all__ = [
    "DT_S",
    "RUNS",
    "SEED_DERIVATIVE_CAUSALITY",
    "WINDOW_S",
    "GraphRun",
    "bond_graph_stage",
    "simulate_graphs",
]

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
    """The graph's equations and its RK4 states (k + 1, n_states) over the window, rolled out
    by the equations' compiled kernel."""

    s = get_scenario(run.scenario)
    eq = assemble(run.build(model, s))
    x0 = run.state(model, np.array(s.q0), np.array(s.v0))
    _, xs = eq.compiled().simulate(x0, duration_s=WINDOW_S, dt_s=dt, u=run.inputs(model))
    return eq, xs


def compiled_vs_python(eq: Any, xs: np.ndarray, u: dict, every: int = 25) -> float:
    """The compiled rates against the Python assembly's (:meth:`StateEquations.rhs`) at every
    ``every``-th state xs of a run: the largest gap of each port's rates (the states of one
    name, e.g. IC.p[0..n]: one unit) relative to their largest |rate| over those states, the
    worst port. (Per port, not per variable: a rate that is zero by structure, the slew
    joint's ṗ on a level base, is exactly 0 in the kernel and round-off in Python.)"""
    sub = xs[::every]
    got = eq.compiled().rhs(sub, u)
    ref = np.array([eq.rhs(x, u) for x in sub])
    ports = [name.split("[")[0] for name in eq.state_names]
    worst = 0.0
    for port in dict.fromkeys(ports):
        cols = [i for i, p in enumerate(ports) if p == port]
        scale = float(np.max(np.abs(ref[:, cols])))
        gap = float(np.max(np.abs(got[:, cols] - ref[:, cols])))
        worst = max(worst, gap / scale if scale > 0 else gap)
    return worst


def _mujoco(scenario: str, dt: float) -> np.ndarray:

    s = dataclasses.replace(get_scenario(scenario), duration_s=WINDOW_S)
    return run_mujoco(s, dt=dt).q


def _plain_vs_ic_field(model: Any, plain_eq: Any, xs: np.ndarray, ic: Any) -> float:
    """Largest relative gap between Fig. 10's and Fig. 11's momentum rates along Fig. 10's
    path xs (every 25th state): ṗ of the IC-field graph ``ic`` against M q̈ + Ṁ q̇ from
    Fig. 10's ẋ."""
    worst = 0.0
    plain_c, ic_c = plain_eq.compiled(), ic.compiled()
    for x in xs[::25]:
        (q,), (v,) = plain_arm_joints(model, x[None])
        qdd = plain_arm_joints(model, plain_c.rhs(x)[None])[1][0]  # (ṗ_J / J) → q̈
        m = model.mass_matrix(q[None])[0]
        mdot = np.einsum("kij,k->ij", model.mass_matrix_derivative(q[None])[0], v)
        pd = ic_c.rhs(_ic_state(model, q, v), {"tau": np.zeros(2)})[2:]
        worst = max(worst, float(np.max(np.abs(m @ qdd + mdot @ v - pd)) / np.max(np.abs(pd))))
    return worst


def simulate_graphs(model_name: str, model: Any) -> dict[str, dict]:
    """Simulate the listed seed graphs of a shipped model and measure their agreement.

    Returns:
        graph name -> {``scenario``, ``duration_s``, ``dt_s``, ``integrator`` ('rk4'),
        ``eliminated`` (elements in derivative causality, eliminated), ``derivative_method``
        (the Python assembly's; the compiled kernel differentiates by dual numbers),
        ``mujoco_rad`` (largest joint-angle gap to MuJoCo's RK4 over the window), and for a
        state that is not a linear map of MuJoCo's ``mujoco_half_step_rad`` (the same at
        dt/2) and ``order`` (log2 of their ratio); the plain arm adds ``ic_field_rad`` (its
        path against the IC-field graph's) and ``ic_field_rhs_rel`` (momentum rates against
        the IC-field's along its path, relative)}. The second value maps each graph to its
        compiled rates' gap to the Python assembly's along its path
        (:func:`compiled_vs_python`).
    """

    out: dict[str, dict] = {}
    paths: dict[str, tuple[Any, np.ndarray]] = {}
    compiled: dict[str, float] = {}
    for name, run in RUNS.items():
        if get_scenario(run.scenario).model != model_name:
            continue
        eq, xs = _rollout(model, run, DT_S)
        compiled[name] = compiled_vs_python(eq, xs, run.inputs(model))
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
    return out, compiled


#: What the seed says of each graph's causality: the plain rigid-body arm of Figure 10 "cannot
#: be solved explicitly as derivative causality exists"; every IC-field graph is explicit.
SEED_DERIVATIVE_CAUSALITY = {"arm_plain": True}


def _simulated_graph_checks(
    run: ModelRun, sims: dict[str, dict], compiled: dict[str, float]
) -> tuple[list, list]:
    """The checks and table rows of the simulated seed graphs (:func:`simulate_graphs`)."""
    rows, status = [], []
    for name, a in sims.items():
        window = f"{a['scenario']}, first {a['duration_s']:g} s, RK4 {a['dt_s'] * 1e3:g} ms"
        checks = []
        if "order" not in a:
            checks.append(("bond_graph_rollout", a["mujoco_rad"], "path = MuJoCo's (round-off)"))
        else:
            checks.append(("bond_graph_truncation", a["mujoco_rad"], "path vs MuJoCo's [rad]"))
            checks.append(("bond_graph_order", abs(a["order"] - 4.0), "the gap is RK4's (order 4)"))
        if "ic_field_rad" in a:
            checks.append(
                ("bond_graph_rhs", a["ic_field_rhs_rel"], "momentum rates = the IC-field's")
            )
            checks.append(
                ("bond_graph_truncation", a["ic_field_rad"], "path vs the IC-field graph's [rad]")
            )
        ok_all = True
        for key, err, what in checks:
            tol = tolerance(key)
            bound = tol.bound(True)
            ok = bool(err <= bound)
            ok_all &= ok
            run.checks.append(
                CheckResult(
                    f"{run.name}/bond graph {name} simulated: {what}",
                    "bond_graph",
                    float(err),
                    bound,
                    tol.why,
                    ok,
                    note=window,
                )
            )
        half = f"{a['mujoco_half_step_rad']:.2g} ({a['order']:.2f})" if "order" in a else "—"
        vs_ic = (
            f"rates {a['ic_field_rhs_rel']:.1e} rel., path {a['ic_field_rad']:.2g} rad"
            if "ic_field_rad" in a
            else "—"
        )
        eliminated = ", ".join(a["eliminated"]) or "none"
        if a["derivative_method"]:
            eliminated += f" ({a['derivative_method']})"
        rows.append(
            [
                name,
                window,
                eliminated,
                f"{a['mujoco_rad']:.2g}",
                half,
                vs_ic,
                f"{compiled[name]:.1e} rel." if name in compiled else "—",
            ]
        )
        status.append("pass" if ok_all else "fail")
    return rows, status


def bond_graph_stage(run: ModelRun, model, opts: RunOptions, fig_dir: Path | None) -> None:
    """The seed's bond graphs of a shipped model: causality, states, simulations against
    MuJoCo (:func:`simulate_graphs`), diagrams."""

    if not run.shipped:
        return
    # The model on the supply vessel's regular sea: the deck's twist a flow source (MSf).
    extra = (BASE_GRAPHS_BY_MODEL[run.name](vessel_regular_motion(), model),)
    entries = summaries(run.name, model=model, extra=extra)
    sims, compiled = simulate_graphs(run.name, model)
    keep = ("name", "states", "derivative_causality", "algebraic_loops", "description")
    run.data["bond_graphs"] = [
        {
            **{k: e[k] for k in keep},
            "simulated": e["name"] in sims,
            "agreement": sims.get(e["name"]),
        }
        for e in entries
    ]
    rows, status = [], []
    for e in entries:
        expect = SEED_DERIVATIVE_CAUSALITY.get(e["name"], False)
        got = bool(e["derivative_causality"])
        ok = got == expect and not e["algebraic_loops"]
        run.checks.append(
            CheckResult(
                f"{run.name}/bond graph {e['name']}: causality as the seed states",
                "bond_graph",
                0.0 if ok else 1.0,
                0.0,
                "The seed says Figure 10 (plain rigid-body arm) has derivative causality and every "
                "IC-field graph is explicit; error 1 means the analysis disagrees.",
                ok,
                note=f"derivative causality: {e['derivative_causality'] or 'none'}",
            )
        )
        rows.append(
            [
                e["name"],
                e["states"],
                ", ".join(e["derivative_causality"]) or "none",
                ", ".join(e["algebraic_loops"]) or "none",
                e["description"],
            ]
        )
        status.append("pass" if ok else "fail")
    sim_rows, sim_status = _simulated_graph_checks(run, sims, compiled)
    blocks: list[object] = [
        Paragraph(
            "Each graph is built from elements (Se/MSe, Sf/MSf, R, C, I, TF/MTF, 0/1 "
            "junctions and the IC-field of seed section 3.1) and given causality by the "
            "sequential causality assignment procedure with preferred integral "
            "causality. Its state equations are assembled numerically from the graph and "
            "checked in the test suite against the direct Lagrange/IC-field right-hand "
            "side to 1e-12. The last graph stands the model on the supply vessel's deck "
            "in the regular sea of vessel_regular: the deck's twist is a modulated flow "
            "source MSf_base on a third port of the IC-field, whose states stay θ and "
            "p = M θ̇ + M_qb V₀ (integral causality), checked against Newton-Euler on the "
            "moving base to round-off in the test suite."
        ),
        Table(
            ["graph", "states", "derivative causality", "algebraic loops", "what it is"],
            rows,
            status,
        ),
    ]
    if sims:
        blocks += [
            Paragraph(
                "Simulated from their own equations: each graph's equations are traced once "
                "into a compiled kernel (the same element equations evaluated on tracers: "
                "straight-line code), rolled out by RK4 "
                f"at {DT_S * 1e3:g} ms over the first {WINDOW_S:g} s of a scenario (with its "
                "joint friction) and compared with MuJoCo's RK4 at the same step; the last "
                "column compares the compiled rates with the Python assembly's at every 25th "
                "state of the run (each state variable relative to its largest rate). Storage "
                "in derivative causality (Figure 10's translational inertias) is eliminated "
                "through the junction structure, as 20-sim does: its effort is the inertia "
                "times the derivative of the flow the junctions give it, differentiated "
                "exactly (by complex steps in Python, by dual numbers in the kernel), and the "
                "resulting linear equations are solved at every evaluation. "
                "Where the graph's state is a constant linear map of MuJoCo's (qpos, qvel) — "
                "Figure 10's angular momenta and body angles, the pendulum's (θ, J θ̇) — RK4 "
                "gives the same path to round-off. An IC-field state p = M(θ) θ̇ is not such "
                "a map, so its RK4 path differs from MuJoCo's by RK4's own truncation error: "
                "halving the step shrinks that gap 16-fold (order 4), which a modelling error "
                "would not. Figure 10 against Figure 11: the same momentum rates at every "
                "state of the run, to round-off: the seed's two drawings of the arm are one "
                "machine."
            ),
            Table(
                [
                    "graph",
                    "run",
                    "eliminated",
                    "vs MuJoCo [rad]",
                    "at dt/2 (order)",
                    "vs IC-field (Fig. 11)",
                    "compiled vs Python",
                ],
                sim_rows,
                sim_status,
            ),
        ]
    if fig_dir is not None:
        paths = save_diagrams(run.name, fig_dir / "bond_graphs", model=model, dpi=90, extra=extra)
        for path in paths:
            blocks.append(
                Figure(
                    f"bond_graphs/{path.name}",
                    f"{path.stem}: bonds with half-arrows (power direction) and causal strokes.",
                )
            )
    run.sections.append(Section(f"{run.name}-bond-graphs", f"{run.name}: bond graphs", blocks))
