"""What the engines' wire means for the machine: the three wire laws in the slack-wire run.

A finding, not a check: the same crane, ball and throw, integrated natively with each law of
:mod:`bgcrane.laws.wire`, measured by what a crane engineer asks of a slack wire: how long it is
slack, how high the ball rises, and how hard the wire snaps taut again.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bgcrane.laws.wire import WIRE_LAWS
from bgcrane.scenarios import get_scenario

from ..report.figures import plt, save, slug
from ..report.html import Figure, Paragraph, Table
from .scenario_runs import run_native

__all__ = ["WHAT_IT_IS", "law_metrics", "wire_law_blocks", "wire_law_runs"]

#: One line per law, for the report's table.
WHAT_IT_IS = {
    "physical": "a real wire: no force when slack, pulls only, max(0, S + D)",
    "smooth_cable": "MuJoCo >= 4.1's cable: smooth pull-only S(1 + D/√(S²+D²)), at most 3S",
    "slack_damped": "MuJoCo < 4.1's tendon: S + D, damper acts when slack, may push",
}


def law_metrics(t: np.ndarray, q: np.ndarray, series: dict) -> dict[str, float]:
    """Slack-wire figures of one run.

    Args:
        t: times (T,) [s]; q: states (T, 6) (payload centre in q[:, 3:6]).
        series: :meth:`bgcrane.crane.system.CraneSystem.wire_series` of the run.

    Returns:
        dict of floats: ``slack_time_s`` (time with l ≤ l₀, the wire geometrically slack,
        whatever force its law gives then), ``first_slack_s`` and ``retaut_s`` (start and end
        of the first slack interval; None if none), ``rise_m`` (highest payload centre above
        its start), ``snap_tension_n`` (largest tension after the wire is taut again),
        ``min_tension_n`` (most negative tension: < 0 means the wire pushed); None where
        the run has no such interval.
    """
    slack = series["stretch"] <= 0.0
    dt = np.diff(t)
    out = {
        "slack_time_s": float(np.sum(dt[slack[:-1]])),
        "rise_m": float(np.max(q[:, 5]) - q[0, 5]),
        "min_tension_n": float(min(np.min(series["tension"]), 0.0)),
        "first_slack_s": None,
        "retaut_s": None,
        "snap_tension_n": None,
    }
    idx = np.flatnonzero(slack)
    if len(idx):
        first = int(idx[0])
        after = np.flatnonzero(~slack[first:])
        out["first_slack_s"] = float(t[first])
        if len(after):
            back = first + int(after[0])
            out["retaut_s"] = float(t[back])
            out["snap_tension_n"] = float(np.max(series["tension"][back:]))
    return out


def wire_law_runs(scenario, *, method: str, dt: float, known: dict | None = None):
    """The scenario run natively with each wire law.

    Args:
        scenario: a :class:`bgcrane.scenarios.Scenario` with a payload, or its name.
        method, dt: integrator and step.
        known: law → a native trajectory of this scenario already run with that law (reused).

    Returns:
        dict law → (trajectory of :func:`validate.stages.scenario_runs.run_native`, wire series,
        :func:`law_metrics`).
    """

    s = get_scenario(scenario) if isinstance(scenario, str) else scenario
    out = {}
    for law in WIRE_LAWS:
        traj = (known or {}).get(law) or run_native(s, method=method, dt=dt, wire_semantics=law)
        series = s.native_system(wire_semantics=law).wire_series(traj.q, traj.v)
        out[law] = (traj, series, law_metrics(traj.t_s, traj.q, series))
    return out


def _figure(runs: dict, engine_law: str, path: Path) -> Path:
    pyplot = plt()
    fig, (ax1, ax2) = pyplot.subplots(2, 1, figsize=(9, 6.4), sharex=True)
    for law, (traj, series, _) in runs.items():
        t = traj.t_s
        window = t <= 3.0
        label = law + (" (the engine's)" if law == engine_law else "")
        style = {"physical": "-", "smooth_cable": "--", "slack_damped": ":"}[law]
        ax1.plot(t[window], traj.q[window, 5] - traj.q[0, 5], ls=style, lw=1.5, label=label)
        ax2.plot(t[window], series["tension"][window] / 1e3, ls=style, lw=1.5, label=label)
    ax1.set_ylabel("payload height above start [m]")
    ax1.legend(fontsize=8)
    ax1.set_title("The ball thrown up at 6 m/s: the wire goes slack and snaps taut", fontsize=10)
    ax2.set_ylabel("wire tension [kN]")
    ax2.set_xlabel("t [s]")
    ax2.axhline(0.0, color="0.6", lw=0.8)
    ax2.legend(fontsize=8)
    return save(fig, path)


def wire_law_blocks(runs: dict, probe, *, run_name: str, fig_dir: Path | None):
    """The report blocks (paragraph, table, figure) and the JSON rows of the comparison.

    Args:
        runs: :func:`wire_law_runs`.
        probe: the engine's :class:`validate.engines.probes.WireLawProbe`.
        run_name: the model's name (for file names).
        fig_dir: figure folder, or None.
    """
    rows, data = [], []
    for law, (_, _, m) in runs.items():
        engine = law == probe.law
        rows.append(
            [
                law + (" (engine)" if engine else ""),
                WHAT_IT_IS[law],
                f"{m['slack_time_s']:.3f}",
                f"{m['rise_m']:.3f}",
                "-" if m["snap_tension_n"] is None else f"{m['snap_tension_n'] / 1e3:.1f}",
                f"{m['min_tension_n'] / 1e3:.1f}",
            ]
        )
        data.append({"law": law, "engine": engine, **m})
    phys, cable, old = (runs[law][2] for law in ("physical", "smooth_cable", "slack_damped"))
    text = (
        "What the engine's wire means for the machine (a finding, not a check). The "
        "slack-wire run integrated natively with each wire law of bgcrane.laws.wire, same crane, "
        "ball, throw and step. " + probe.summary() + " The trajectory checks above compare "
        "the native model with the law the engine applies; this table shows what choosing a "
        "law does to the machine."
    )
    if phys["snap_tension_n"] is not None and cable["snap_tension_n"] is not None:
        text += (
            f" The physical wire is slack for {phys['slack_time_s']:.2f} s and snaps taut "
            f"with {phys['snap_tension_n'] / 1e3:.0f} kN; the smooth cable, whose tension is "
            f"capped at 3 S, is slack as long ({cable['slack_time_s']:.2f} s) but snaps with "
            f"{cable['snap_tension_n'] / 1e3:.0f} kN, a softer snap than a real wire gives, "
            "which a lifting analysis (dynamic amplification, snap loads) must not inherit. "
            f"The slack-damped law pushes the ball at the throw ({old['min_tension_n'] / 1e3:.0f}"
            f" kN) and drags it while slack, so it is slack for only "
            f"{old['slack_time_s']:.2f} s."
        )
    blocks: list[object] = [
        Paragraph(text),
        Table(
            [
                "wire law",
                "what it is",
                "slack time [s]",
                "ball rises [m]",
                "snap tension [kN]",
                "most negative tension [kN]",
            ],
            rows,
        ),
    ]
    if fig_dir is not None:
        fname = f"{slug(run_name)}_wire_laws.png"
        _figure(runs, probe.law, fig_dir / fname)
        blocks.append(
            Figure(
                fname,
                "The first 3 s of the slack-wire run with each wire law: payload height and "
                "wire tension (negative: the wire pushes).",
            )
        )
    return blocks, data
