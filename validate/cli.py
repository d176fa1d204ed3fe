"""The ``validate`` command: cross-check a model against Pinocchio and MuJoCo, write a report."""

from __future__ import annotations

import argparse
import sys

__all__ = ["build_parser", "main"]

MODELS = ("pendulum", "arm", "crane")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``validate`` (kept import-light: no engine is imported here)."""
    p = argparse.ArgumentParser(
        prog="validate",
        description="Cross-check bgcrane's native bond-graph/Lagrange models against Pinocchio "
        "(mass matrix, Coriolis, gravity, dynamics, Jacobians) and report the errors against "
        "stated tolerances. Exit status: 0 every check passed, 1 a check failed, 2 a usage or "
        "input error.",
    )
    src = p.add_mutually_exclusive_group()
    src.add_argument(
        "--model",
        choices=(*MODELS, "all"),
        default=None,
        help="a shipped model, or 'all' (default: crane, unless --urdf is given)",
    )
    src.add_argument("--urdf", metavar="FILE", help="a URDF serial chain of your own")
    p.add_argument(
        "--samples",
        type=int,
        default=1000,
        metavar="N",
        help="random (q, q̇, τ) samples for the static cross-check (default: 1000)",
    )
    p.add_argument(
        "--seed", type=int, default=0, metavar="S", help="seed of the random samples (default: 0)"
    )
    p.add_argument("--quiet", action="store_true", help="print only failures and the verdict")
    p.add_argument(
        "--debug",
        action="store_true",
        help="show the full traceback of an error instead of one line",
    )
    return p


def _print_table(results, *, quiet: bool, out=sys.stdout) -> None:
    width = max(len(r.name) for r in results)
    if not quiet:
        print(f"{'check':<{width}}  {'error':>9}  {'tolerance':>9}  verdict", file=out)
    for r in results:
        if quiet and r.passed:
            continue
        verdict = "pass" if r.passed else "FAIL"
        print(f"{r.name:<{width}}  {r.error:9.2e}  {r.tolerance:9.0e}  {verdict}", file=out)


def main(argv: list[str] | None = None) -> int:
    """Run ``validate``; returns the exit status (0 pass, 1 a check failed, 2 bad input)."""
    from bgcrane.errors import BgcraneError

    parser = build_parser()
    args = parser.parse_args(argv)
    if args.samples < 1:
        parser.error(f"--samples must be at least 1, got {args.samples}")
    try:
        import bgcrane
        from validate.static_check import run_static_check

        if args.urdf:
            models = [bgcrane.load(args.urdf)]
        else:
            names = MODELS if args.model == "all" else (args.model or "crane",)
            models = [bgcrane.load(n) for n in names]
        results = []
        for m in models:
            print(
                f"validate: {m.name}: static cross-check with Pinocchio, {args.samples} samples",
                file=sys.stderr,
            )
            results.extend(run_static_check(m, samples=args.samples, seed=args.seed))
    except BgcraneError as exc:
        if args.debug:
            raise
        print(f"validate: error: {exc}", file=sys.stderr)
        return 2
    _print_table(results, quiet=args.quiet)
    failed = [r for r in results if not r.passed]
    print(f"{len(results) - len(failed)} passed, {len(failed)} failed")
    return 1 if failed else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
