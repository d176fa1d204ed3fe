"""The crane moved by oil in the crane's report: ``crane_hydraulic_lift`` (issue 19).

The operator's valve commands (:func:`bgcrane.control.lift.hydraulic_lift_commands`) lift, slew
and lower the 20 t ball; :func:`bgcrane.hydraulics.kernel.simulate` integrates the crane with
its circuit (Rodas4P on the compiled kernel, where a C compiler works; else scipy's Radau on
the Python reference, :func:`bgcrane.hydraulics.solve.simulate`). No engine simulates oil, so the
checks are physics
(:mod:`validate.stages.hydraulic_checks`): the bond graph against the node equations, the power
balance at every instant and over the run, ω_h of a locked cylinder, the open-valve steady
state, the stiff-oil limit. The run's recorded slew torque and cylinder forces drive both
engines in the rollouts section (``crane_hydraulic_lift`` there); here the mechanical side so
driven is held against the hydraulic run itself (first order in the step: the efforts are
held over each step).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np

from bgcrane.bondgraph import assign_causality, draw
from bgcrane.control.lift import HYDRAULIC_DT_S, hydraulic_lift_commands
from bgcrane.graphs.hydraulic import crane_hydraulic, cylinder_bench
from bgcrane.hydraulics.circuit import Circuit
from bgcrane.scenarios import hydraulic_lift_run, hydraulic_plant

from ..report.figures import plt, save, slug
from ..report.html import Figure, Paragraph, Section, Table
from ..results.tolerances import tolerance
from . import hydraulic_checks as hc
from .hydraulic_checks import jacobian
from .scenario_runs import run_native
from .static_check import CheckResult, check_table
from .trajectories import measured_conditions

__all__ = ["explicit_step", "hydraulic_stage"]

#: Vapour pressure of the oil, gauge [Pa]: below it a line would cavitate.
VAPOUR_PRESSURE_PA = -1.0e5
#: The stiff-oil limit's criterion: path differences shrink at least fivefold per tenfold β.
STIFF_RATIO = 0.2


def explicit_step(plant, x: np.ndarray, u: dict) -> dict[str, float]:
    """The largest eigenvalue magnitudes of the plant's Jacobian at x (central differences)
    and the steps explicit RK4 would need there to stay stable: 2.785/|λ| on the negative
    real axis, 2.828/|λ| on the imaginary axis (its stability region's extent on each)."""

    lam = np.linalg.eigvals(jacobian(lambda y: plant.rhs(0.0, y, u), x))
    real = float(np.max(-lam.real))
    imag = float(np.max(np.abs(lam.imag)))
    return {
        "largest_decay_1_s": real,
        "largest_frequency_rad_s": imag,
        "rk4_step_s": min(2.785 / max(real, 1e-300), 2.828 / max(imag, 1e-300)),
    }


def _figure(r: dict, plant, fig_dir: Path, name: str) -> str:
    t = r["t"]
    h = plant.hydraulics
    fig, ax = plt().subplots(3, 2, figsize=(11.5, 10.5), sharex=True)
    for key in r:
        if key.startswith("pressure."):
            ax[0, 0].plot(t, r[key] / 1e6, lw=1.0, label=key[9:])
    ax[0, 0].axhline(h.relief.cracking_pressure_pa / 1e6, color="k", ls="--", lw=0.8,
                     label="relief setting")  # fmt: skip
    ax[0, 0].set_ylabel("pressure [MPa]")
    ax[0, 0].legend(fontsize=7, ncol=2)
    ax[0, 0].set_title("node pressures")
    circ = plant.circuit
    for v in circ.valves:
        ax[0, 1].plot(t, r["x"][:, 12 + circ.index[f"{v.name}.spool"]] * 1e3, label=v.name)
    ax[0, 1].set_ylabel("spool position [mm]")
    ax[0, 1].legend(fontsize=8)
    ax[0, 1].set_title("valve spools")
    for key in r:
        if key.startswith("flow."):
            ax[1, 0].plot(t, r[key] * 1e3, lw=1.0, label=key[5:])
    ax[1, 0].set_ylabel("flow [l/s]")
    ax[1, 0].legend(fontsize=7, ncol=2)
    ax[1, 0].set_title("flows (oil at tank pressure)")
    for j, label in enumerate(plant.system.model.joint_names):
        ax[2, 0].plot(t, r["x"][:, j], label=label)
    ax[2, 0].set_ylabel("joint angle [rad]")
    ax[2, 0].set_xlabel("t [s]")
    ax[2, 0].legend(fontsize=8)
    ax[2, 0].set_title("the crane")
    balance = r["pump_work"] - r["loss_work"] - r["tank_work"]
    ax[2, 1].plot(t, (r["energy"] - r["energy"][0] - balance) / r["pump_work"][-1])
    ax[2, 1].set_ylabel("ΔE − (W_pump − W_loss) [of W_pump]")
    ax[2, 1].set_xlabel("t [s]")
    ax[2, 1].set_title("the energy balance over the run")
    ax[1, 1].plot(t, r["pump"] / 1e3, color="k", lw=1.4, label="pump")
    for key in ("valves", "counterbalance", "cross_relief", "relief", "friction", "leakage"):
        ax[1, 1].plot(t, r[key] / 1e3, lw=1.0, label=f"loss: {key}")
    ax[1, 1].plot(t, r["mechanics"] / 1e3, lw=1.0, ls="--", label="into the crane")
    ax[1, 1].set_ylabel("power [kW]")
    ax[1, 1].legend(fontsize=7, ncol=2)
    ax[1, 1].set_title("power")
    fig.suptitle("crane_hydraulic_lift: lift, slew and lower by the valves")
    fig.tight_layout()
    fname = f"{slug(name)}_hydraulic_lift.png"
    save(fig, fig_dir / fname)
    return fname


def _graph_figure(plant, fig_dir: Path, name: str) -> str:

    circ = Circuit(plant.hydraulics, ["boom_cylinder"], slew=False)
    g = cylinder_bench(circ, 1.0e5)
    fig = draw(g, assign_causality(g), title="the boom cylinder's circuit (on the test bench)")
    fname = f"{slug(name)}_hydraulic_graph.png"
    save(fig, fig_dir / fname)
    return fname


def hydraulic_stage(run, model, opts, fig_dir: Path | None) -> None:
    """The shipped crane's hydraulic lift: the run, its physics checks, figures and JSON."""

    if not (run.shipped and run.name == "crane"):
        return
    tight = measured_conditions(run, opts)
    plant = hydraulic_plant()
    h = plant.hydraulics
    r = hydraulic_lift_run()
    t = r["t"]
    balance = r["pump_work"] - r["loss_work"] - r["tank_work"]
    closure = float(np.max(np.abs(r["energy"] - r["energy"][0] - balance)) / r["pump_work"][-1])
    graph = hc.graph_error(plant, states=4)
    instant = hc.instant_power_error(plant, states=4)
    omega = [hc.natural_frequency_error(h, c) for c in h.cylinders]
    steady = hc.steady_state(h)
    stiff = hc.stiff_limit(h)
    eq = plant.system.equipment
    limits = np.array(
        [eq.slew_motor.max_torque_n_m, *(c.max_force_n for c in eq.cylinders.values())]
    )
    effort_ratio = float(np.max(np.abs(r["efforts"]) / limits))
    held = {}
    for dt in (HYDRAULIC_DT_S, HYDRAULIC_DT_S / 2):
        nat = run_native("crane_hydraulic_lift", dt=dt, wire_semantics="physical")
        x = r["x"]
        q = np.array([np.interp(nat.t_s, t, x[:, j]) for j in range(6)]).T
        held[dt] = {
            "joint_max_rad": float(np.max(np.abs(nat.q[:, :3] - q[:, :3]))),
            "payload_max_m": float(np.max(np.linalg.norm(nat.q[:, 3:] - q[:, 3:], axis=1))),
        }
    order = float(
        np.log2(held[HYDRAULIC_DT_S]["joint_max_rad"] / held[HYDRAULIC_DT_S / 2]["joint_max_rad"])
    )
    pmin = min(float(np.min(r[k])) for k in r if k.startswith("pressure."))

    causal = assign_causality(crane_hydraulic(plant.circuit, plant.system))
    steps = [
        explicit_step(plant, r["x"][i], hydraulic_lift_commands(float(t[i])))
        for i in np.linspace(0, len(t) - 1, 5).astype(int)
    ]
    rk4 = min(s["rk4_step_s"] for s in steps)

    ratio = max(later / earlier for earlier, later in itertools.pairwise(stiff))
    replay = held[HYDRAULIC_DT_S]["joint_max_rad"]
    rows = [
        ("bond graph against the node equations, circuit", graph["oil"], "hydraulic_graph"),
        ("bond graph against the node equations, crane", graph["mechanics"], "hydraulic_graph"),
        ("power balance at single instants", instant["balance"], "hydraulic_power"),
        ("the oil's energy rate against its energy function", instant["oil_rate"],
         "hydraulic_energy_rate"),
        ("energy balance over the run (of the pump's work)", closure, "hydraulic_energy"),
        ("ω_h of a locked cylinder against the linearised bench", max(w for w, _ in omega),
         "hydraulic_omega"),
        ("open-valve steady state against the orifice and area equations", steady.error,
         "hydraulic_steady"),
        ("replayed efforts against the hydraulic run, joints [rad]", replay,
         "hydraulic_replay"),
    ]  # fmt: skip
    checks = []
    for label, value, key in rows:
        tol = tolerance(key)
        bound = float(tol.bound(tight))
        ok = bool(np.isfinite(value) and value <= bound)
        name = f"{run.name}/crane_hydraulic_lift: {label}"
        checks.append(CheckResult(name, "hydraulics", float(value), bound, tol.why, ok))
    for label, value, bound, why in (
        ("efforts within the actuators' limits (largest fraction)", effort_ratio, 1.0,
         "The slew torque and cylinder forces the oil produced, over the slew drive's and the "
         "cylinders' ratings (models/crane_equipment.toml), which MuJoCo's ctrlrange enforces: "
         "beyond 1 the engines would not see the same efforts."),
        ("bond graph: storage ports in derivative causality and algebraic loops",
         len(causal.derivative) + len(causal.loops), 0.0,
         f"The crane's hydraulic graph (SCAP): {causal.states} states, every oil volume, "
         "spool and the IC-field in integral causality; orifices and reliefs as conductances "
         "(effort in), so no algebraic loop."),
        ("stiff-oil limit: successive path differences, largest ratio (must be ≤ 0.2)",
         ratio, STIFF_RATIO,
         "The bench's piston path at β = 1.2e9 … 1.2e12 Pa under the same commands: the "
         "compressible share of the flow is ∝ 1/β, so successive differences must shrink at "
         "least fivefold per tenfold β (measured 0.107, 0.096): the paths converge to the "
         "incompressible limit."),
        ("no line below the oil's vapour pressure [MPa gauge, must be ≥ −0.1]",
         -pmin / 1e6, -VAPOUR_PRESSURE_PA / 1e6,
         "A line sucked below about −0.1 MPa gauge would cavitate, which the model does not "
         "describe: the make-up valves must prevent it (the value shown is −p_min)."),
    ):  # fmt: skip
        checks.append(
            CheckResult(
                f"{run.name}/crane_hydraulic_lift: {label}",
                "hydraulics",
                float(value),
                float(bound),
                why,
                bool(np.isfinite(value) and value <= bound),
            )
        )
    run.checks.extend(checks)
    works = {k: float(np.trapezoid(r[k], t)) for k in (
        "pump", "relief", "cross_relief", "pump_leakage", "valves", "counterbalance",
        "anti_cavitation", "leakage", "friction", "end_stop_damping", "mechanics",
    )}  # fmt: skip
    relief_on = t[r["relief"] > 0.0]
    cross_on = t[r["cross_relief"] > 0.0]
    nodes = {
        k[9:]: {"min_pa": float(np.min(r[k])), "max_pa": float(np.max(r[k]))}
        for k in r
        if k.startswith("pressure.")
    }
    run.data["hydraulics"] = {
        "scenario": "crane_hydraulic_lift",
        "parameters": h.path,
        "duration_s": float(t[-1]),
        "integrator": str(r["integrator"]),
        "rtol": 1e-7,
        "nfev": int(r["nfev"]),
        "njev": int(r["njev"]),
        "rk4_stable_step_s": rk4,
        "explicit_step": steps,
        "pump_work_j": float(r["pump_work"][-1]),
        "loss_work_j": float(r["loss_work"][-1]),
        "energy_change_j": float(r["energy"][-1] - r["energy"][0]),
        "energy_balance_rel": closure,
        "works_j": works,
        "nodes": nodes,
        "relief_open_s": [float(relief_on[0]), float(relief_on[-1])] if relief_on.size else None,
        "cross_relief_open_s": [float(cross_on[0]), float(cross_on[-1])] if cross_on.size else None,
        "efforts_max": [float(x) for x in np.max(np.abs(r["efforts"]), axis=0)],
        "effort_limit_fraction": effort_ratio,
        "graph_error": graph,
        "causality": causal.summary(),
        "power_error": instant,
        "natural_frequency": [
            {
                "cylinder": c,
                "error": w,
                "positions_m": [s for s, _ in rows_],
                "omega_h_rad_s": [o for _, o in rows_],
            }
            for c, (w, rows_) in zip(h.cylinders, omega, strict=True)
        ],
        "steady_state": {
            "solved": [float(x) for x in steady.solved],
            "simulated": [float(x) for x in steady.simulated],
            "error": steady.error,
        },
        "stiff_limit_m": stiff,
        "replay": {f"{dt:g}": v for dt, v in held.items()},
        "replay_order": order,
    }
    blocks = [
        Paragraph(
            "The crane moved by oil (models/crane_hydraulics.toml; bgcrane.hydraulics): a "
            "pressure-compensated pump with a relief valve, a proportional 4/3 valve per "
            "actuator, the two cylinders behind counterbalance valves and the slew motor with "
            "cross-port reliefs and make-up valves. The operator's commands lift the boom and "
            "jib (0.5-4 s), slew (3-9 s) and lower (8-11.5 s). Integrated with "
            f"{r['integrator']} (rtol 1e-7: {int(r['nfev'])} evaluations of the right-hand "
            f"side, {int(r['njev'])} of its Jacobian); explicit RK4 would need steps of "
            f"{rk4:.2g} s or less there (the stiffest oil volumes and orifices), below the "
            f"1 ms the engines use. The pump delivered {r['pump_work'][-1] / 1e6:.3g} MJ, of "
            f"which the valves' throttling took {works['valves'] / 1e6:.3g} MJ and the "
            f"counterbalance valves {works['counterbalance'] / 1e6:.3g} MJ; the balance closes "
            f"to {closure:.2g} of the pump's work.",
        ),
        Paragraph(
            "Pressures are gauge pressures against the tank; flows are oil volumes at tank "
            "pressure per second. Every bond carries the work pressure p̃ = β(1 − e^{−p/β}) "
            "(1.2 % below p at 30 MPa) on the oil side, which makes a chamber a C-field that "
            "conserves energy exactly; with p·Q and a capacitance V/β the balance would leak "
            "V̇p²/2β. "
            + (
                f"The main relief valve opened from {relief_on[0]:.2f} s to {relief_on[-1]:.2f} s."
                if relief_on.size
                else "The main relief valve did not open (the pump's compensator held the line "
                "below it)."
            )
            + (
                f" The slew motor's cross-port reliefs opened between {cross_on[0]:.2f} s and "
                f"{cross_on[-1]:.2f} s, stopping the slew's inertia."
                if cross_on.size
                else ""
            ),
        ),
        check_table(checks),
        Table(
            ["replay step [s]", "joints [rad]", "payload [m]"],
            [
                [f"{dt:g}", f"{v['joint_max_rad']:.3g}", f"{v['payload_max_m']:.3g}"]
                for dt, v in held.items()
            ],
            caption="The mechanical side alone (RK4, physical wire) driven by the oil's "
            f"recorded efforts held over each step, against the hydraulic run: first order in "
            f"the step (measured order {order:.2f}); the same replay drives MuJoCo in the "
            "rollouts section.",
        ),
    ]
    if fig_dir is not None:
        blocks.append(
            Figure(
                _figure(r, plant, fig_dir, run.name),
                "crane_hydraulic_lift: node pressures (the dashed line the relief setting), "
                "spool positions, flows, the pump's power against its losses and the power "
                "into the crane, the joint angles, and the energy balance's residual.",
            )
        )
        blocks.append(
            Figure(
                _graph_figure(plant, fig_dir, run.name),
                "The boom cylinder's circuit as a bond graph with causal strokes (SCAP): every "
                "oil volume and spool in integral causality, orifices as conductances (effort "
                "in), no algebraic loop. The crane's graph has three such circuits on the "
                "IC-field of seed Fig. 14.",
            )
        )
    run.sections.append(
        Section(f"{slug(run.name)}-hydraulics", f"{run.name}: the crane moved by oil", blocks)
    )
