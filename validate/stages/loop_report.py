"""The loops stage's report section: what the checks compare and cannot see, the table of
the comparisons, the benchmark's rows, the cylinder-mass study's tables, and the figure of the
rollouts (joints, their difference against the bound, the closures' violation)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bgcrane.errors import NumericalError

from ..report.figures import plt, save, slug
from ..report.html import Figure, Paragraph, Section, Table
from .loop_runs import SOFT_D2


def _section(run, label, target, data, ro, fig_dir, opts) -> Section:
    lm = target.loop
    st = data["states"]
    rl = data["rollout"]
    blocks: list = [
        Paragraph(
            f"{target.mjcf.name}: a tree of {lm.n} joints closed by {len(lm.closures)} "
            f"closures ({lm.m} equations, rank {', '.join(map(str, st['ranks']))}: "
            f"{lm.m - max(st['ranks'])} redundant, e.g. a planar loop's out-of-plane rows). "
            "bgcrane solves the constrained Lagrange equations at index 1 (M q̈ + h = τ + Gᵀλ, "
            "G q̈ = −Ġq̇, minimum-norm λ) and integrates them by RK4 with a projection after "
            "each step (Newton on Φ, then q̇ onto G q̇ = 0). Pinocchio solves the same rigid "
            "equations (constraintDynamics); MuJoCo's equalities are soft (solref, solimp), "
            "so its error against a rigid solution is measured, not assumed away."
        ),
        Paragraph(
            "What these checks cannot see: an error in the file's own numbers (all three read "
            "the same file: the inertia check judges those), nor a mechanism that is wrong but "
            "consistent (a benchmark's reference or closed form is the independent evidence)."
        ),
    ]
    if target.ctrl is not None:
        blocks.append(
            Paragraph(
                "The rollout compared: from home at rest, no slew torque, each cylinder pushing "
                "1.02 × the force that holds the seed's massless-cylinder crane ("
                + ", ".join(f"{u / 1e3:.1f} kN" for u in target.ctrl[1:])
                + "): the forces that lift the seed's model, applied to the crane with "
                "cylinder bodies."
            )
        )
    for note_ in data["readings"]["engine_notes"]:
        blocks.append(Paragraph(f"Pinocchio adapter: {note_}", "note"))
    blocks.append(
        Table(
            ["comparison", "largest difference", "what it shows"],
            [
                [
                    "readings (3 engines)",
                    f"{data['readings']['worst']:.2e}",
                    "joints, masses, closures' anchors at qpos = 0",
                ],
                [
                    f"q̈ vs Pinocchio ({st['count']} states)",
                    f"{st['qdd_vs_pinocchio']:.2e}",
                    "relative; the same rigid equations",
                ],
                [
                    "Gᵀλ vs Pinocchio",
                    f"{st['force_vs_pinocchio']:.2e}",
                    "closure forces in joint space (frame- and redundancy-free)",
                ],
                *[
                    [f"MuJoCo qacc, solimp d = {d}", f"{e:.2e}", "relative; its softness"]
                    for d, e in st["mujoco_qacc"].items()
                ],
                ["softness constant c", f"{st['softness_c']:.3g}", "error ≈ c (1 − d)/d"],
                [
                    f"trajectory vs MuJoCo ({rl['duration_s']:g} s)",
                    f"{rl['max_difference']:.2e}",
                    f"bound {rl['bound']:.2e} (softness {rl['softness_estimate']:.1e}, RK4 "
                    f"{rl['integration_estimate']:.1e})",
                ],
                ["drift |Φ|, projection", f"{rl['drift_projection']:.2e}", "bgcrane, held"],
                [
                    "drift |Φ|, no stabilisation",
                    "failed" if rl["drift_none"] is None else f"{rl['drift_none']:.2e}",
                    rl["drift_none_note"] or "bgcrane, the raw index-1 equations",
                ],
                *[
                    [f"MuJoCo |efc_pos|, d = {d}", f"{e:.2e}", "its equalities opening"]
                    for d, e in rl["mujoco_violation"].items()
                ],
                [
                    "energy − work change",
                    f"{rl['energy_change_native_j']:.2e} J",
                    f"bgcrane; MuJoCo {rl['energy_change_mujoco_j']:.2e} J",
                ],
            ],
        )
    )
    if "trajectory_not_judged" in data:
        blocks.append(Paragraph(data["trajectory_not_judged"], "warn"))
    bench = data.get("benchmark")
    if bench is not None:
        blocks.append(Paragraph(f"{bench['title']}. Source: {bench['source']}"))
        rows = []
        for r in bench["rows"]:
            cells = [
                r["quantity"],
                f"{r['time_s']:g}",
                f"{r['reference']:.16g}" + ("" if r["published"] else " (closed form)"),
            ]
            for eng in ("bgcrane", "Pinocchio", "MuJoCo"):
                c = r["computed"][eng]
                cells.append(f"{c['value']:.12g} (err {c['error']:.1e}, est {c['estimate']:.1e})")
            rows.append(cells)
        blocks.append(
            Table(
                [
                    "quantity",
                    "t [s]",
                    "reference",
                    "bgcrane",
                    "Pinocchio (harness RK4)",
                    "MuJoCo (d = 0.9999)",
                ],
                rows,
                caption="Each computation's value, its error against the reference and its own "
                "estimated error (step halving; MuJoCo also its softness).",
            )
        )
        if not any(r["published"] for r in bench["rows"]):
            blocks.append(
                Paragraph(
                    "No published reference time history of this problem is public here: the "
                    "values above are the exact closed form of the motion (where one exists) or "
                    "only the three computations' agreement.",
                    "warn",
                )
            )
    study = data.get("cylinder_study")
    if study is not None:
        err = study["errors"]
        rows = [
            [f"{s:g}"] + [f"{err[k][i]:.2e}" for k in err] for i, s in enumerate(study["scales"])
        ]
        blocks.append(
            Paragraph(
                "The seed models the cylinders as massless modulated transformers (section 6). "
                "Here they are barrel and rod bodies (models/crane_equipment.toml: steel "
                "sized on the bores and strokes), pinned at both ends: the error of the seed's "
                "reduction is the difference below, with the cylinders' masses × s."
            )
        )
        blocks.append(
            Table(
                ["mass scale s", *err.keys()],
                rows,
                caption="Relative differences against the MTF model (lift: rad, m).",
            )
        )
        h, mv, fr = study["holding_force_n"], study["moving_force_n"], study["frequencies_hz"]
        blocks.append(
            Table(
                ["quantity", "massless (seed)", "steel cylinders"],
                [
                    [
                        "holding forces [kN]",
                        " / ".join(f"{x / 1e3:.1f}" for x in h["mtf"]),
                        " / ".join(f"{x / 1e3:.1f}" for x in h["bodies"]),
                    ],
                    [
                        "moving forces [kN]",
                        " / ".join(f"{x / 1e3:.1f}" for x in mv["mtf"]),
                        " / ".join(f"{x / 1e3:.1f}" for x in mv["bodies"]),
                    ],
                    [
                        "natural frequencies [Hz]",
                        " / ".join(f"{x:.3f}" for x in fr["mtf"]),
                        " / ".join(f"{x:.3f}" for x in fr["bodies"]),
                    ],
                ],
                caption="What the cylinders' real masses change (boom / jib cylinder; "
                "luff / knuckle modes on the shut oil columns).",
            )
        )
    if fig_dir is not None and opts.figures:
        name = _figure(run, label, target, ro, fig_dir)
        blocks.append(
            Figure(
                name,
                "Top: joints, bgcrane (lines) and MuJoCo at d = 0.9999 (dots). Middle: their "
                "largest difference against the bound (softness + integration). Bottom: the "
                "closures' violation: bgcrane with projection and without stabilisation, MuJoCo.",
                alt=f"{label}: loop rollouts",
            )
        )
    return Section(f"{run.name}-loops", f"{label}: closed loops", blocks)


def _figure(run, label, target, ro, fig_dir: Path) -> str:

    pyplot = plt()
    native, raw, m2 = ro["native"], ro["raw"], ro["mujoco"][SOFT_D2]
    half = ro["half"]
    k = min(len(native.q), len(m2.qpos), len(half.q))
    t = native.t_s[:k]
    fig, axs = pyplot.subplots(3, 1, figsize=(8, 8), sharex=True)
    for i in range(min(3, target.loop.n)):
        (line,) = axs[0].plot(t, native.q[:k, i], label=target.loop.joint_names[i])
        axs[0].plot(t, m2.qpos[:k, i], ".", color=line.get_color(), ms=3)
    axs[0].set_ylabel("q [rad or m]")
    axs[0].legend(fontsize=8)
    tc, diff, bound = ro["compared"]
    axs[1].semilogy(tc, np.maximum(diff, 1e-17), label="|bgcrane − MuJoCo|")
    axs[1].semilogy(tc, bound, "--", label="bound")
    axs[1].set_ylabel("largest joint difference")
    axs[1].legend(fontsize=8)
    axs[2].semilogy(t, np.maximum(native.residual_m[:k], 1e-17), label="bgcrane, projection")
    if not isinstance(raw, NumericalError):
        kr = min(k, len(raw.residual_m))
        axs[2].semilogy(t[:kr], np.maximum(raw.residual_m[:kr], 1e-17), label="bgcrane, none")
    axs[2].semilogy(t, np.maximum(m2.violation[:k], 1e-17), label="MuJoCo d = 0.9999")
    axs[2].set_ylabel("max |Φ| [m or rad]")
    axs[2].set_xlabel("t [s]")
    axs[2].legend(fontsize=8)
    fig.suptitle(label)
    name = f"loops_{slug(label)}.png"
    save(fig, fig_dir / name)
    return name
