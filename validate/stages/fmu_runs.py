"""Someone else's FMU run in a child process (:mod:`validate.engines.fmu_sandbox`) at each
communication step, with its map's time limit: a crash, a hang or a NaN ends the child, not
the run, and comes back as a :class:`SandboxRun` saying how it ended and when."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .fmu_map import FmuMap

__all__ = ["SandboxRun", "run_sandboxed"]


@dataclass
class SandboxRun:
    """What the child recorded at one communication step.

    Attributes:
        step_s: h [s]; status: 'ok', 'nan', 'error', 'crash' or 'timeout'; message: why not ok;
        time_s: (N+1,) [s]; values: (N+1, len(read)); inputs: (N, n_in);
        fault_time_s: simulated time of the fault [s] or None.
    """

    step_s: float
    status: str
    message: str
    time_s: np.ndarray
    values: np.ndarray
    inputs: np.ndarray
    fault_time_s: float | None = None


def run_sandboxed(fmap: FmuMap, steps_s: list[float]) -> list[SandboxRun]:
    """Run the FMU in a child process at each communication step of ``steps_s``.

    Returns one :class:`SandboxRun` per step size that started; the last one says how it
    ended. A child killed by a signal ('crash') or by the time limit ('timeout') keeps the
    time it last reported.
    """
    read = fmap.read_list()
    spec = {
        "fmu": str(fmap.fmu),
        "read": read,
        "inputs": fmap.inputs,
        "parameters": fmap.parameters,
        "duration_s": fmap.duration_s,
        "steps_s": list(steps_s),
    }
    with tempfile.TemporaryDirectory(prefix="bgcrane-fmu-") as tmp:
        spec_path, out = Path(tmp) / "spec.json", Path(tmp) / "run"
        spec_path.write_text(json.dumps(spec), encoding="utf-8")
        # The child imports this package from where the parent did, whatever its cwd.
        paths = [str(Path(__file__).parents[2]), os.environ.get("PYTHONPATH", "")]
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in paths if p))
        cmd = [sys.executable, "-m", "validate.engines.fmu_sandbox", str(spec_path), str(out)]
        proc = subprocess.Popen(
            cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env, cwd=tmp,
            start_new_session=True,
        )  # fmt: skip
        ended = "ok"
        try:
            _, err = proc.communicate(timeout=fmap.timeout_s)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            _, err = proc.communicate()
            ended = "timeout"
        err = err.decode("utf-8", "replace")
        if ended == "ok" and proc.returncode != 0:
            ended = "crash" if proc.returncode < 0 else "error"
        statuses = []
        if (Path(f"{out}.json")).is_file():
            statuses = json.loads(Path(f"{out}.json").read_text(encoding="utf-8"))
        runs = []
        for i, st in enumerate(statuses):
            data = np.load(f"{out}.{i}.npz")
            runs.append(
                SandboxRun(
                    steps_s[i], st["status"], st["message"], data["time_s"], data["values"],
                    data["inputs"], st["time_s"],
                )
            )  # fmt: skip
        if ended != "ok":
            last = [ln for ln in err.splitlines() if ln.startswith("t ")]
            t_last = float(last[-1].split()[1]) if last else None
            if ended == "timeout":
                why = f"did not finish within its time limit of {fmap.timeout_s:g} s (wall)"
            elif proc.returncode < 0:
                why = f"its process died of {signal.Signals(-proc.returncode).name}"
            else:
                tail = err.strip().splitlines()[-1:] or ["no message"]
                why = f"its process exited with status {proc.returncode}: {tail[0]}"
            empty = np.zeros((0, len(read)))
            runs.append(
                SandboxRun(steps_s[len(runs)] if len(runs) < len(steps_s) else steps_s[-1],
                           ended, why, np.zeros(0), empty, np.zeros((0, len(fmap.inputs))),
                           t_last)
            )  # fmt: skip
    return runs
