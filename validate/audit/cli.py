"""``validate audit``: the seed audit's table and JSON, or a formula file's verdicts and report."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from bgcrane.errors import BgcraneError, InputError

from ..results.atomic import _refuse_existing, write_dir_atomically, write_file_atomically
from .formula_audit import audit_formulas
from .formula_file import load_formula_file, seed_file_ids
from .formula_report import robot_inertia, write_formula_report
from .search import JSON_KEYS, _fmt

__all__ = ["format_table", "main_audit"]


# =============================================================================== CLI
def format_table(results: Sequence[dict]) -> str:
    """A readable table of the audit (one line per formula and system, then the totals)."""
    lines = [f"{'formula':<32} {'system':<8} {'verdict':<10} {'error':>9}  correction"]
    for r in results:
        err = "-" if r["error"] is None else _fmt(r["error"])
        corr = r["correction"] or ""
        lines.append(f"{r['formula_id']:<32} {r['system']:<8} {r['verdict']:<10} {err:>9}  {corr}")
    counts = {
        v: sum(r["verdict"] == v for r in results) for v in ("agrees", "disagrees", "incomplete")
    }
    lines.append(
        f"{len(results)} checks: {counts['agrees']} agree, {counts['disagrees']} disagree, "
        f"{counts['incomplete']} incomplete"
    )
    return "\n".join(lines)


def main_audit(argv: Sequence[str] | None = None) -> int:
    """``validate audit [--formulas FILE] [--json FILE] [--samples N] [--seed S] [--out DIR]``.

    Returns:
        The seed audit: 0 when it ran (whatever the verdicts), 2 on a usage or input error.
        ``--formulas``: 0 when every formula agrees, 1 when any disagrees or is incomplete,
        2 on a bad formula file (one line naming the formula and the problem).
    """
    p = argparse.ArgumentParser(
        prog="validate audit",
        description="Audit printed formulas against Pinocchio, MuJoCo and the native model: "
        "the seed's (exit 0 when the audit ran), or your own with --formulas FILE (exit 0 "
        "when every formula agrees, 1 when any does not, 2 on a bad file).",
    )
    p.add_argument(
        "--formulas",
        metavar="FILE",
        help="your formula file (TOML: the robot file, coordinates, symbols, formulas; README, "
        "'Check your own equations')",
    )
    p.add_argument("--json", metavar="FILE", help="write every formula's verdict as JSON")
    p.add_argument("--out", metavar="DIR", type=Path, help="with --formulas: the HTML report")
    p.add_argument(
        "--samples",
        type=int,
        default=24,
        metavar="N",
        help="random states per system (default: 24)",
    )
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed (default: 0)")
    p.add_argument("--force", action="store_true", help="replace an existing --json file")
    try:
        args = p.parse_args(list(argv) if argv is not None else None)
    except SystemExit as exc:
        return 0 if exc.code == 0 else 2
    if args.samples < 2:
        print(
            f"validate audit: error: --samples must be at least 2, got {args.samples}",
            file=sys.stderr,
        )
        return 2
    if args.out and not args.formulas:
        print("validate audit: error: --out goes with --formulas", file=sys.stderr)
        return 2

    try:
        if args.json:  # refuse before the work: an earlier file is never replaced unasked
            _refuse_existing(Path(args.json), args.force)
        if args.out:
            _refuse_existing(args.out, args.force)
        seed_ids = None
        if args.formulas:
            seed_ids = seed_file_ids(args.formulas)
        if args.formulas and seed_ids is None:
            ff = load_formula_file(args.formulas)
            rows = audit_formulas(ff, samples=args.samples, seed=args.seed)
        else:
            # through the package: validate.audit.run_audit is the public name (one a user or a
            # test replaces reaches this command)
            from .. import audit

            results = audit.run_audit(samples=args.samples, seed=args.seed, only=seed_ids)
            if seed_ids is not None and args.out:
                why = "a formula file of your own (a seed file's report: validate --model NAME)"
                raise InputError("--out", why, args.formulas)
    except BgcraneError as exc:
        print(f"validate audit: error: {exc}", file=sys.stderr)
        return 2
    if args.formulas and seed_ids is None:
        for r in rows:
            err = "—" if r["error"] is None else f"{r['error']:.2g}"
            head = f"{r['name']:<16} {r['quantity']:<10} {r['verdict']:<11} {err:>8}"
            print(f"{head}  {r['explanation']}")
            if r["corrected"]:
                print(f"{'':<16} corrected: {r['corrected']}")

        lines, _, impossible = robot_inertia(ff)
        for line in lines:
            print(line)
        text = json.dumps(rows, indent=2, ensure_ascii=False) + "\n"
        try:
            if args.out:
                write_dir_atomically(
                    args.out,
                    lambda folder: write_formula_report(
                        ff, rows, folder, samples=args.samples, seed=args.seed
                    ),
                    force=args.force,
                )
            if args.json:
                write_file_atomically(args.json, text, force=args.force)
        except BgcraneError as exc:
            print(f"validate audit: error: {exc}", file=sys.stderr)
            return 2
        return 0 if all(r["verdict"] == "agrees" for r in rows) and not impossible else 1
    print(format_table(results))
    if seed_ids is not None:  # a seed file through --formulas: its exit code
        code = 0 if all(r["verdict"] == "agrees" for r in results) else 1
    else:
        code = 0
    if args.json:
        text = (
            json.dumps(
                [{k: r[k] for k in JSON_KEYS} for r in results], indent=2, ensure_ascii=False
            )
            + "\n"
        )
        try:
            write_file_atomically(args.json, text, force=args.force)
        except BgcraneError as exc:
            print(f"validate audit: error: {exc}", file=sys.stderr)
            return 2
    return code
