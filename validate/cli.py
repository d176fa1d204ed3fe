"""The ``validate`` command: cross-check a model against Pinocchio and MuJoCo, write a report."""

from __future__ import annotations

import argparse
import datetime as _dt
import os
import sys
import time
from pathlib import Path

__all__ = ["build_parser", "main"]

from .options import positive_float, positive_int
from .results.document import dumps as _dumps
from .results.document import results_document

MODELS = ("pendulum", "arm", "crane")
INTEGRATORS = ("rk4", "euler")
#: Simulated time of the crane in an irregular sea (vessel_irregular, --sea) unless --duration
#: [s]: bgcrane.scenarios.VESSEL_IRREGULAR's, written here so that --help imports nothing
#: (tests/test_cli.py holds them equal).
VESSEL_IRREGULAR_S = 600.0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``validate`` (import-light: no engine is imported here)."""
    p = argparse.ArgumentParser(
        prog="validate",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=(
            "Cross-check bgcrane's native bond-graph/Lagrange models against Pinocchio (mass\n"
            "matrix, Coriolis, gravity, dynamics, Jacobians) and MuJoCo (rollouts, energy,\n"
            "cylinder transmission), analyse the bond graphs' causality, and write an HTML/PNG\n"
            "report with every error against its stated tolerance.\n\n"
            "  validate --model crane          the main job\n"
            "  validate --model all --json r.json\n"
            "  validate --urdf my_arm.urdf --mjcf my_arm.xml\n"
            "  validate --fmu their.fmu --map their.map.toml   (runs the FMU's code)\n"
            "  validate audit                  check the seed report's printed formulas\n"
            "  validate export-fmu --model crane --out crane.fmu\n"
            "  validate sweep examples/operability.toml   an operability study on Dask"
        ),
        epilog="Exit status: 0 every check passed, 1 a check failed, 2 a usage or input error.",
    )
    src = p.add_mutually_exclusive_group()
    src.add_argument(
        "--model",
        choices=(*MODELS, "all"),
        default=None,
        help="a shipped model, or 'all' of them (default: crane)",
    )
    src.add_argument(
        "--urdf",
        metavar="FILE",
        help="your own URDF robot (a serial chain or a kinematic tree): static cross-check "
        "with Pinocchio, and geometry and rollouts against MuJoCo (its import of the URDF, "
        "or --mjcf)",
    )
    src.add_argument(
        "--benchmark",
        metavar="NAME",
        help="an IFToMM multibody benchmark problem (models/benchmarks: "
        "andrews_squeezer, n_four_bar, bricard, ...; 'list' lists them): bgcrane, Pinocchio "
        "and MuJoCo against its published reference",
    )
    p.add_argument(
        "--mjcf",
        metavar="FILE",
        help="the MJCF of the same machine as --urdf (default: MuJoCo's own import of the "
        "URDF); files by different people are compared element by element. Alone: a "
        "mechanism with closed loops (equality connect/weld), checked three ways",
    )
    p.add_argument(
        "--floating",
        action="store_true",
        help="with --urdf: the root link flies free (a legged robot, a humanoid): Pinocchio's "
        "free flyer and MuJoCo's free joint, q = (position, quaternion x y z w, joints), "
        "v = (local linear and angular velocity, joint rates); free-flight rollouts",
    )
    p.add_argument(
        "--fmu",
        metavar="FILE",
        help="someone else's FMI 2.0 co-simulation FMU to cross-check against the robot file "
        "(--urdf/--mjcf or the map's); this runs the FMU's binary, in a child process with a "
        "time limit",
    )
    p.add_argument(
        "--map",
        metavar="FILE",
        help="with --fmu: the TOML map of the FMU's variables to the robot's joints "
        "(README, 'Checking someone else's FMU')",
    )
    p.add_argument(
        "--fmu-timeout",
        type=positive_float,
        metavar="S",
        default=None,
        help="wall-time limit of the FMU's child process [s] (default: the map's, else 120)",
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        type=Path,
        help="report folder (default: a new folder reports/NAME-DATE); never "
        "overwritten unless --force",
    )
    p.add_argument(
        "--force", action="store_true", help="replace an existing --out folder or --json file"
    )
    p.add_argument(
        "--duration",
        type=positive_float,
        metavar="S",
        default=None,
        help="simulated time of each scenario [s] (default: each scenario's own, 10 s or more; "
        "the speed-accuracy sweep runs at most 3 s)",
    )
    p.add_argument(
        "--dt",
        type=positive_float,
        metavar="S",
        default=1e-3,
        help="time step of the native-vs-MuJoCo comparison [s] (default: 0.001)",
    )
    p.add_argument(
        "--integrator",
        choices=INTEGRATORS,
        default="rk4",
        help="integrator of the native-vs-MuJoCo comparison, the same on both sides (default: rk4)",
    )
    p.add_argument(
        "--sea",
        nargs=2,
        type=positive_float,
        metavar=("HS", "TP"),
        default=None,
        help="run the crane's irregular-sea scenario (vessel_irregular, "
        f"{VESSEL_IRREGULAR_S:g} s unless --duration) at another sea state: JONSWAP with "
        "significant wave height HS [m] and peak period TP [s] through the supply vessel's "
        "RAOs (default: 2.5 m, 8 s, beam seas)",
    )
    p.add_argument(
        "--rao",
        metavar="FILE",
        default=None,
        help="the vessel's RAO table for vessel_irregular, a CSV in the format of "
        "models/vessels/README.md (default: the MSS supply vessel's)",
    )
    p.add_argument(
        "--heading",
        type=float,
        metavar="DEG",
        default=90.0,
        help="wave heading relative to the ship for --sea [deg] (0 following, 90 beam, "
        "180 head sea; default: 90)",
    )
    p.add_argument(
        "--samples",
        type=positive_int,
        metavar="N",
        default=1000,
        help="random (q, q̇, τ) states of the static cross-check (default: 1000)",
    )
    p.add_argument(
        "--seed", type=int, metavar="S", default=0, help="seed of every random draw (default: 0)"
    )
    p.add_argument(
        "--json",
        metavar="FILE",
        type=Path,
        help="also write the machine-readable results here (schema: README)",
    )
    p.add_argument(
        "--no-report", action="store_true", help="write no HTML report (the table and --json only)"
    )
    p.add_argument(
        "--jobs",
        type=positive_int,
        metavar="N",
        default=min(4, os.cpu_count() or 1),
        help="worker processes for scenarios and the audit; results do not depend on it "
        "(default: the number of CPUs, at most 4)",
    )
    p.add_argument(
        "--no-audit",
        action="store_true",
        help="skip the seed-formula audit section",
    )
    p.add_argument(
        "--stages",
        type=_stage_list,
        metavar="NAMES",
        help="run only these stages, comma-separated (of: " + ", ".join(STAGE_NAMES) + "); "
        "the JSON's options list them (default: every stage)",
    )
    p.add_argument(
        "--quiet",
        action="store_true",
        help="no progress on stderr; print only failed checks and the verdict",
    )
    p.add_argument(
        "--debug",
        action="store_true",
        help="show the full traceback of an error instead of one line",
    )
    return p


#: The stages ``--stages`` may name: validate.runner.STAGES's and the seed audit, spelled here
#: so that ``validate --help`` imports no stage (tests/test_cli.py holds the lists equal).
STAGE_NAMES = (
    "inertia", "static", "fmu", "geometry", "cylinders", "rollouts", "vessel", "ahc", "hydraulics",
    "speed_accuracy", "bond_graphs", "loops", "performance", "audit",
)  # fmt: skip


def _stage_list(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    bad = [n for n in names if n not in STAGE_NAMES]
    if not names or bad:
        raise argparse.ArgumentTypeError(
            f"stages among {', '.join(STAGE_NAMES)}, comma-separated; got {text!r}"
        )
    return names


def _print_table(checks, *, quiet: bool, out=None) -> None:
    out = sys.stdout if out is None else out  # today's stdout, not the one at import
    if not checks:
        return
    width = max(len(c.name) for c in checks)
    if not quiet:
        print(f"{'check':<{width}}  {'error':>9}  {'tolerance':>9}  verdict", file=out)
    for c in checks:
        if quiet and c.passed:
            continue
        verdict = "pass" if c.passed else "FAIL"
        print(f"{c.name:<{width}}  {c.error:9.2e}  {c.tolerance:9.1e}  {verdict}", file=out)


def _default_out(label: str) -> Path:
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%d-%H%M%S")
    base = Path("reports") / f"{label}-{stamp}"
    out, k = base, 1
    while out.exists():
        k += 1
        out = Path(f"{base}-{k}")
    return out


def main_export_fmu(argv: list[str]) -> int:
    """``validate export-fmu --model crane --out FILE [--force]``: the crane as an FMI 2.0
    co-simulation FMU (:func:`validate.engines.fmu_export.export_crane_fmu`); exit 0, or 2 on bad
    input (an existing file without --force, no C compiler, fmpy missing)."""
    p = argparse.ArgumentParser(
        prog="validate export-fmu",
        description="Write the crane (cylinders, slew motor, wire, payload) as a standalone "
        "FMI 2.0 co-simulation FMU: C generated from the compiled rollout's traced right-hand "
        "side, RK4 inside fmi2DoStep, a linux64 binary and its sources; beside it the FMI "
        "cross-check's reference results (<id>_ref.csv, _ref.opt, _in.csv) from the native "
        "rollout.",
    )
    p.add_argument("--model", choices=("crane",), default="crane", help="the model (crane)")
    p.add_argument("--out", metavar="FILE", required=True, help="the .fmu file to write")
    p.add_argument("--force", action="store_true", help="replace an existing file")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    args = p.parse_args(argv)
    from bgcrane.errors import BgcraneError, ReportError

    from .engines.fmu_export import export_crane_fmu
    from .engines.fmu_reference import reference_paths, write_reference

    try:
        for p_ in [Path(args.out), *reference_paths(args.out)]:
            if p_.exists() and not args.force:  # refused before anything is written
                raise ReportError(f"{p_} exists; pass --force to replace it")
        path = export_crane_fmu(args.out, force=args.force)
        refs = write_reference(path, force=args.force)
    except BgcraneError as exc:
        if args.debug:
            raise
        print(f"validate export-fmu: error: {exc}", file=sys.stderr)
        return 2
    print(f"validate export-fmu: wrote {path} and {', '.join(r.name for r in refs)}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run ``validate``; returns the exit status (0 pass, 1 a check failed, 2 bad input)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "audit":
        from .audit.cli import main_audit

        return main_audit(argv[1:])
    if argv and argv[0] == "export-fmu":
        return main_export_fmu(argv[1:])
    if argv and argv[0] == "sweep":
        from .sweep import main_sweep

        return main_sweep(argv[1:])
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.mjcf and args.model:
        parser.error("--mjcf goes with --urdf, or alone (the shipped models bring their own MJCF)")
    if args.benchmark and args.mjcf:
        parser.error("--benchmark brings its own MJCF")
    if args.benchmark == "list":
        from .stages.loop_cases import benchmark_names, load_benchmark

        for name in benchmark_names():
            print(f"{name}: {load_benchmark(name).title}")
        return 0
    if args.fmu and args.model:
        parser.error("--fmu goes with the robot file of the FMU's machine (--urdf or the map's)")
    if args.floating and (not args.urdf or args.fmu):
        parser.error("--floating goes with --urdf (a robot file of your own, without --fmu)")
    if bool(args.fmu) != bool(args.map):
        parser.error("--fmu and --map go together")

    from bgcrane.errors import BgcraneError

    try:
        return _run(args, argv)
    except BgcraneError as exc:
        if args.debug:
            raise
        print(f"validate: error: {exc}", file=sys.stderr)
        return 2


def _refused_for_inertia(mjcf: str) -> bool:
    """Whether an MJCF file has a body whose inertia, as written, no body could have."""
    from bgcrane.errors import BgcraneError
    from bgcrane.rigid.plausibility import realizability

    from .engines.mjcf_links import mjcf_links

    try:
        links = mjcf_links(mjcf)
    except BgcraneError:
        return False
    return any(not realizability(m).passed for m in links.masses)


def _run(args, argv: list[str]) -> int:
    import bgcrane

    from .results.atomic import _refuse_existing, write_dir_atomically, write_file_atomically
    from .runner import RunOptions

    opts = RunOptions(
        samples=args.samples,
        seed=args.seed,
        duration_s=args.duration,
        dt_s=args.dt,
        integrator=args.integrator,
        quiet=args.quiet,
        figures=not args.no_report,
        debug=args.debug,
        jobs=args.jobs,
        sea=tuple(args.sea) if args.sea else None,
        heading_deg=args.heading,
        rao=args.rao,
        stages=args.stages,
    )
    if args.fmu:
        from .stages.fmu_map import load_map

        # A bad map (unknown variable, wrong causality, unit) is bad input: exit 2, now.
        fmap = load_map(args.map, fmu=args.fmu, urdf=args.urdf, mjcf=args.mjcf)
        if args.fmu_timeout is not None:
            fmap.timeout_s = args.fmu_timeout
        opts.fmu_map = fmap
        args.urdf = str(fmap.urdf)
        args.mjcf = str(fmap.mjcf) if fmap.mjcf else None
    if args.sea or args.rao:
        flag = "--sea" if args.sea else "--rao"
        if args.urdf or (args.model not in (None, "crane", "all")):
            raise bgcrane.InputError(
                flag, "a run of the crane (--model crane or all)", args.sea or args.rao
            )
        from bgcrane.scenarios import VESSEL_IRREGULAR, vessel_irregular

        # A bad sea state or RAO file is bad input: refused now, exit 2 naming the field.
        sea = args.sea or (VESSEL_IRREGULAR["hs_m"], VESSEL_IRREGULAR["tp_s"])
        vessel_irregular(*sea, heading_deg=args.heading, duration_s=1.0, rao=args.rao)
    derived_dir = None
    if args.urdf:
        model = bgcrane.load(args.urdf, floating=args.floating)
        if args.mjcf and not Path(args.mjcf).is_file():
            raise bgcrane.ModelFileError(args.mjcf, "MJCF file not found")
        if not args.mjcf and not args.fmu:
            import tempfile

            from .engines.urdf_mujoco import derive

            # No MJCF: MuJoCo's own URDF import of the same file (README, "MuJoCo from the
            # URDF alone"); the copy goes into the report. If MuJoCo refuses it, the run
            # goes on with the static checks and says why.
            derived_dir = tempfile.TemporaryDirectory(prefix="bgcrane-mjcf-")
            target = Path(derived_dir.name) / f"{Path(args.urdf).stem}.mujoco.urdf"
            try:
                opts.derived_mjcf[str(model.urdf_path)] = derive(
                    args.urdf, target, floating=args.floating
                )
                opts.derived_files.append(str(target))
                args.mjcf = str(target)
            except bgcrane.ModelFileError as exc:
                opts.derived_mjcf[str(model.urdf_path)] = {
                    "from": str(model.urdf_path), "error": str(exc)
                }  # fmt: skip
        if args.mjcf:
            from .engines.mujoco_backend import load_model

            try:
                load_model(args.mjcf)  # a file MuJoCo refuses or warns about is bad input
            except bgcrane.ModelFileError as exc:
                # ... unless what it refuses is an inertia no body has: that is a finding of
                # the inertia check (exit 1), and the run goes on without MuJoCo.
                if "inertia" not in str(exc) or not _refused_for_inertia(args.mjcf):
                    raise
                opts.refused_mjcf[str(model.urdf_path)] = {"file": args.mjcf, "error": str(exc)}
                args.mjcf = None
        targets = [(model, args.mjcf, False)]
        label = Path(args.fmu).stem if args.fmu else Path(args.urdf).stem
    elif args.mjcf or args.benchmark:
        from .stages.loop_cases import load_benchmark, loop_target

        # An MJCF with loops, or a benchmark problem: bgcrane reads the file first (a file it
        # cannot read is bad input, exit 2, before any engine sees it), then MuJoCo compiles it.
        bench = load_benchmark(args.benchmark) if args.benchmark else None
        target = loop_target(bench.path if bench else args.mjcf, bench)
        from .engines.loop_reading import read_loop_file
        from .engines.mujoco_backend import load_model

        read_loop_file(target.mjcf)  # what the engines' parsers would misread: bad input
        load_model(str(target.mjcf))  # a file MuJoCo refuses or warns about is bad input
        targets = [(target, str(target.mjcf), bench is not None)]
        label = target.name
    else:
        names = MODELS if args.model == "all" else (args.model or "crane",)
        targets = [(bgcrane.load(n), str(bgcrane.model_path(n, "mjcf")), True) for n in names]
        label = args.model or "crane"
    out = None if args.no_report else (args.out or _default_out(label))
    # Refuse before spending minutes: an earlier report or JSON is never overwritten unasked.
    if out is not None:
        _refuse_existing(out, args.force)
    if args.json is not None:
        _refuse_existing(args.json, args.force)

    runs = []
    audit: dict[str, object] = {"rows": None, "paths": []}

    def fill(folder: Path | None) -> None:
        from .report.builder import write_report_files
        from .results.provenance import provenance
        from .runner import run_all

        start = time.perf_counter()
        done, audit["rows"], audit["paths"] = run_all(
            targets,
            opts,
            folder,
            audit=not args.no_audit and (args.stages is None or "audit" in args.stages),
        )
        runs.extend(done)
        if folder is not None:
            doc = results_document(runs, opts, audit["rows"])
            prov = provenance(argv, seed=opts.seed)
            prov["timings_s"] = {r.name: r.timings_s for r in runs}
            prov["wall_s"] = time.perf_counter() - start
            prov["jobs"] = opts.jobs
            for derived in opts.derived_files:
                import shutil

                shutil.copy(derived, folder / Path(derived).name)
            write_report_files(folder, runs, doc, prov, opts, audit=audit)

    if out is None:
        fill(None)
    else:
        write_dir_atomically(out, fill, force=args.force)
    doc = results_document(runs, opts, audit["rows"])
    if args.json is not None:
        write_file_atomically(args.json, _dumps(doc), force=args.force)
    checks = [c for r in runs for c in r.checks]
    _print_table(checks, quiet=args.quiet)
    for r in runs:
        for f in r.failures:
            print(f"{r.name}: stage '{f['stage']}' FAILED: {f['message']}")
    for r in runs:
        soft = [x["link"] for x in r.data.get("inertia", {}).get("links", [])
                if x["verdict"] == "implausible"]  # fmt: skip
        if soft:
            names = ", ".join(soft[:5]) + (f" and {len(soft) - 5} more" if len(soft) > 5 else "")
            print(f"note: {r.name}: implausible inertia (a finding, not failing): {names}")
    if args.fmu and not args.mjcf:
        print("note: no MJCF given: the FMU was compared with Pinocchio only")
    elif opts.refused_mjcf:
        print("note: MuJoCo refused --mjcf (an inertia no body has): static checks only")
    elif any("error" in d for d in opts.derived_mjcf.values()):
        print(
            "note: no --mjcf given, and MuJoCo's URDF import refused the file: static checks only"
        )
    elif opts.derived_mjcf:
        print("note: no --mjcf given: MuJoCo's model was derived from the URDF (report)")
    if derived_dir is not None:
        derived_dir.cleanup()
    failed = sum(not c.passed for c in checks)
    stage_failures = sum(len(r.failures) for r in runs)
    print(
        f"{len(checks) - failed} passed, {failed} failed"
        + (f" ({stage_failures} stage(s) could not finish)" if stage_failures else "")
    )
    if out is not None:
        print(f"report: {out / 'index.html'}")
    return 0 if doc["passed"] else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
