"""The loop stage's cases: an MJCF with closures as the runner's target (``validate --mjcf
FILE`` alone), the shipped benchmark problems (``models/benchmarks``, ``validate --benchmark
NAME``) read from their TOML, and a case's initial state (keyframe, controls)."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bgcrane.errors import ModelFileError
from bgcrane.paths import data_dir
from bgcrane.rigid.loops import LoopModel

__all__ = [
    "BENCHMARKS_DIR",
    "Benchmark",
    "LoopTarget",
    "benchmark_names",
    "load_benchmark",
    "loop_target",
]

#: The benchmark problems shipped in ``models/benchmarks`` (``validate --benchmark NAME``).
BENCHMARKS_DIR = data_dir() / "benchmarks"


@dataclass(frozen=True)
class Benchmark:
    """A benchmark problem: the MJCF and its metadata (``models/benchmarks/NAME.toml``).

    Attributes:
        name: the file stem. path: the MJCF. title, source: what and whose.
        duration_s, timestep_s: the run. initial: the keyframe of the initial state.
        ctrl: constant motor controls. engine: MuJoCo's settings (solref, solimp) as written.
        references: the reference values (dicts of the TOML's ``[[reference]]``).
        meta: the whole TOML.
    """

    name: str
    path: Path
    title: str
    source: str
    duration_s: float
    timestep_s: float
    initial: str
    ctrl: np.ndarray
    references: tuple[dict, ...]
    meta: dict = field(default_factory=dict)


def benchmark_names() -> tuple[str, ...]:
    """The shipped benchmark problems, by name."""
    return tuple(sorted(p.stem for p in BENCHMARKS_DIR.glob("*.toml")))


def load_benchmark(name_or_path: str | Path) -> Benchmark:
    """A shipped benchmark by name, or a ``.toml`` beside its MJCF.

    Raises:
        ModelFileError: no such benchmark, or a TOML without the keys the stage reads.
    """
    path = Path(name_or_path)
    if path.suffix != ".toml":
        path = BENCHMARKS_DIR / f"{name_or_path}.toml"
    if not path.is_file():
        raise ModelFileError(
            path, f"no such benchmark; the shipped ones: {', '.join(benchmark_names())}"
        )
    try:
        meta = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ModelFileError(path, f"not TOML: {exc}") from None
    for key in ("title", "source", "duration_s", "timestep_s"):
        if key not in meta:
            raise ModelFileError(path, "a benchmark needs this key", element=key)
    xml = path.with_suffix(".xml")
    engine = meta.get("engine", {})
    return Benchmark(
        name=path.stem,
        path=xml,
        title=str(meta["title"]),
        source=str(meta["source"]),
        duration_s=float(meta["duration_s"]),
        timestep_s=float(meta["timestep_s"]),
        initial=str(meta.get("initial", "")),
        ctrl=np.asarray(engine.get("ctrl", []), dtype=float),
        references=tuple(meta.get("reference", [])),
        meta=meta,
    )


@dataclass
class LoopTarget:
    """What the runner runs for an MJCF with loops (``validate --mjcf FILE`` alone, or
    ``--benchmark NAME``): a model without a URDF.

    Attributes:
        name: the report's name (the benchmark's, or the file's stem).
        mjcf: the file. loop: bgcrane's model of it. benchmark: its metadata, or None.
    """

    name: str
    mjcf: Path
    loop: LoopModel
    benchmark: Benchmark | None = None
    #: Constant motor controls of the rollouts instead of the keyframe's (the crane's lift).
    ctrl: np.ndarray | None = None
    #: No URDF: :class:`validate.results.model_run.ModelRun` records None.
    urdf_path: None = None
    #: The runner's marker: only the stages of an MJCF with loops apply.
    loops: bool = True
    floating: bool = False


def loop_target(mjcf: str | Path, benchmark: Benchmark | None = None) -> LoopTarget:
    """Read an MJCF (bgcrane's reader: bad input is a one-line ModelFileError) as a target."""
    path = Path(mjcf)
    return LoopTarget(
        name=benchmark.name if benchmark else path.stem,
        mjcf=path,
        loop=LoopModel.from_mjcf(path),
        benchmark=benchmark,
    )


def _initial_state(target: LoopTarget):
    lm = target.loop
    keys = lm.description.keyframes
    name = target.benchmark.initial if target.benchmark else ""
    if name in keys:
        q0, v0, ctrl = keys[name]
    elif keys:
        q0, v0, ctrl = next(iter(keys.values()))
    else:
        q0, v0, ctrl = np.zeros(lm.n), np.zeros(lm.n), np.zeros(len(lm.motors))
    if target.benchmark is not None and target.benchmark.ctrl.size:
        ctrl = target.benchmark.ctrl
    if target.ctrl is not None:
        ctrl = target.ctrl
    return np.asarray(q0, float), np.asarray(v0, float), np.asarray(ctrl, float)
