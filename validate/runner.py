"""Run every check of a model (static, rollouts, energy, bond graphs, cylinders) into results."""

from __future__ import annotations

import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

from bgcrane.errors import BgcraneError

from .report import Figure, Paragraph, Section, Table
from .static_check import CheckResult

__all__ = ["ModelRun", "RunOptions", "run_model"]


@dataclass
class RunOptions:
    """Options of one ``validate`` run.

    Attributes:
        samples: random states of the static cross-check.
        seed: seed of every random draw.
        duration_s: simulated time of each scenario [s] (None: each scenario's own, >= 10 s).
        dt_s: time step of the fixed-step comparisons [s].
        integrator: integrator of the native-vs-MuJoCo comparison ('rk4', 'euler').
        quiet: no progress on stderr.
        figures: draw figures (False for JSON-only runs).
        debug: let a stage's exception propagate instead of recording it.
    """

    samples: int = 1000
    seed: int = 0
    duration_s: float | None = None
    dt_s: float = 1e-3
    integrator: str = "rk4"
    quiet: bool = False
    figures: bool = True
    debug: bool = False


@dataclass
class ModelRun:
    """Everything measured on one model.

    Attributes:
        name: model name.
        urdf: the URDF file; mjcf: the MJCF file or None.
        checks: every check with its error and tolerance.
        sections: report sections (their figures are in the report folder).
        data: JSON-ready results per stage (``scenarios``, ``bond_graphs``, ...).
        failures: stages that could not finish: ``stage``, ``message``, and ``time_s``,
            ``state`` for numerical faults.
        timings_s: wall time of each stage [s] (kept apart from the deterministic results).
        shipped: a shipped model loaded by name (its scenarios, bond graphs and equipment
            apply); False for a user's own URDF, whatever its robot name.
    """

    name: str
    urdf: str
    mjcf: str | None
    shipped: bool = False
    checks: list[CheckResult] = field(default_factory=list)
    sections: list[Section] = field(default_factory=list)
    data: dict[str, object] = field(default_factory=dict)
    failures: list[dict] = field(default_factory=list)
    timings_s: dict[str, float] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        """Every check passed and every stage finished."""
        return not self.failures and all(c.passed for c in self.checks)

    def as_dict(self) -> dict:
        """The deterministic, JSON-ready results (no timings)."""
        out = {
            "name": self.name,
            "urdf": self.urdf,
            "mjcf": self.mjcf,
            "passed": self.passed,
            "checks": [c.as_dict() for c in self.checks],
            "failures": self.failures,
        }
        out.update(self.data)
        return out


def _progress(opts: RunOptions, text: str) -> None:
    if not opts.quiet:
        print(f"validate: {text}", file=sys.stderr, flush=True)


def static_stage(run: ModelRun, model, opts: RunOptions, fig_dir: Path | None) -> None:
    """Static cross-check with Pinocchio, closed forms and properties."""
    from .figures import slug, static_error_figure
    from .static_check import run_static_check
    from .tolerances import tolerance

    checks = run_static_check(model, samples=opts.samples, seed=opts.seed)
    run.checks.extend(checks)
    blocks: list[object] = [
        Paragraph(
            f"{opts.samples} seeded random states (q, q̇, τ) (seed {opts.seed}); angles uniform in "
            "[−π, π], rates in [−2, 2] rad/s, efforts up to the model's gravity torque. Each error "
            "is the largest difference over the samples divided by the largest norm of Pinocchio's "
            "value. " + tolerance("static").reason
        )
    ]
    if fig_dir is not None:
        fname = f"{slug(run.name)}_static_errors.png"
        static_error_figure(
            checks,
            fig_dir / fname,
            title=f"{run.name}: native vs Pinocchio over {opts.samples} states",
        )
        blocks.append(
            Figure(
                fname,
                "Error distributions of every static quantity against "
                "Pinocchio (log scale), with the tolerance.",
            )
        )
    rows = [[c.name.split("/", 1)[1], c.error, c.tolerance, c.passed] for c in checks]
    blocks.append(
        Table(
            ["quantity", "error", "tolerance", "verdict"],
            rows,
            ["pass" if c.passed else "fail" for c in checks],
        )
    )
    run.sections.append(Section(f"{run.name}-static", f"{run.name}: static cross-check", blocks))


#: What the seed says of each graph's causality: the plain rigid-body arm of Figure 10 "cannot
#: be solved explicitly as derivative causality exists"; every IC-field graph is explicit.
SEED_DERIVATIVE_CAUSALITY = {"arm_plain": True}


def bond_graph_stage(run: ModelRun, model, opts: RunOptions, fig_dir: Path | None) -> None:
    """The seed's bond graphs of a shipped model: causality, states, diagrams."""
    from bgcrane.bondgraph import save_diagrams, summaries

    if not run.shipped:
        return
    entries = summaries(run.name, model=model)
    keep = ("name", "states", "derivative_causality", "algebraic_loops", "description")
    run.data["bond_graphs"] = [{k: e[k] for k in keep} for e in entries]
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
    blocks: list[object] = [
        Paragraph(
            "Each graph is built from elements (Se/MSe, Sf/MSf, R, C, I, TF/MTF, 0/1 "
            "junctions and the IC-field of seed section 3.1) and given causality by the "
            "sequential causality assignment procedure with preferred integral "
            "causality. Its state equations are assembled numerically from the graph and "
            "checked in the test suite against the direct Lagrange/IC-field right-hand "
            "side to 1e-12."
        ),
        Table(
            ["graph", "states", "derivative causality", "algebraic loops", "what it is"],
            rows,
            status,
        ),
    ]
    if fig_dir is not None:
        paths = save_diagrams(run.name, fig_dir / "bond_graphs", model=model, dpi=90)
        for path in paths:
            blocks.append(
                Figure(
                    f"bond_graphs/{path.name}",
                    f"{path.stem}: bonds with half-arrows (power direction) and causal strokes.",
                )
            )
    run.sections.append(Section(f"{run.name}-bond-graphs", f"{run.name}: bond graphs", blocks))


#: The stages, in order; each takes (run, model, options, figure folder or None).
def _rollouts(run, model, opts, fig_dir):
    from .rollout_stage import rollout_stage

    rollout_stage(run, model, opts, fig_dir)


def _geometry(run, model, opts, fig_dir):
    from .geometry_stage import geometry_stage

    geometry_stage(run, model, opts, fig_dir)


def _cylinders(run, model, opts, fig_dir):
    from .geometry_stage import cylinder_stage

    cylinder_stage(run, model, opts, fig_dir)


STAGES = [
    ("static", static_stage),
    ("geometry", _geometry),
    ("cylinders", _cylinders),
    ("rollouts", _rollouts),
    ("bond_graphs", bond_graph_stage),
]


def run_model(
    model, *, mjcf: str | None, opts: RunOptions, fig_dir: Path | None, shipped: bool = False
) -> ModelRun:
    """Run every stage on one model; a stage that fails is recorded, the others still run.

    Args:
        model: the native :class:`bgcrane.Model`.
        mjcf: the MJCF file of the same machine, or None (no rollouts).
        opts: run options.
        fig_dir: where figures go (None: no figures).
        shipped: the model is a shipped one, loaded by name.
    """
    run = ModelRun(model.name, str(model.urdf_path), mjcf, shipped=shipped)
    for name, stage in STAGES:
        _progress(opts, f"{run.name}: {name}")
        start = time.perf_counter()
        try:
            stage(run, model, opts, fig_dir)
        except BgcraneError as exc:
            if opts.debug:
                raise
            entry = {"stage": name, "message": str(exc)}
            for attr in ("time_s", "state"):
                val = getattr(exc, attr, None)
                if val is not None:
                    entry[attr] = val if attr == "time_s" else [float(x) for x in val]
            run.failures.append(entry)
            run.sections.append(
                Section(
                    f"{run.name}-{name}-failure",
                    f"{run.name}: {name} FAILED",
                    [Paragraph(str(exc), "warn")],
                )
            )
        except Exception as exc:  # a bug, not bad input: keep the other results, show it
            if opts.debug:
                raise
            run.failures.append(
                {
                    "stage": name,
                    "message": f"internal error: {exc!r}",
                    "traceback": traceback.format_exc(limit=5),
                }
            )
            run.sections.append(
                Section(
                    f"{run.name}-{name}-failure",
                    f"{run.name}: {name} FAILED (internal error)",
                    [Paragraph(repr(exc), "warn")],
                )
            )
        run.timings_s[name] = time.perf_counter() - start
    return run
