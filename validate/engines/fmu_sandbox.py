"""Run someone else's FMU in a child process (``python -m validate.engines.fmu_sandbox SPEC OUT``).

An FMU is code: loading it runs its binary inside the process that loads it. ``validate``
therefore never loads an imported FMU itself:
:func:`validate.stages.fmu_runs.run_sandboxed` starts this module in a child process with a
time limit, and a crash (a signal), a hang (the limit) or a NaN inside the FMU ends that child
only. The parent reads what was recorded up to the
fault and reports it; the rest of the run and the report go on.

The child drives the FMU with fmpy's ``FMU2Slave`` (FMI 2.0 co-simulation): it sets the
map's parameters, evaluates each input at every communication point (a scripted profile, or
a controller on the FMU's measured outputs, :func:`input_value`), calls ``fmi2DoStep`` with
the fixed communication step, and records the variables the parent asked for after
initialisation and after every step. It writes them as ``.npz`` (``time_s`` (N+1,), ``values``
(N+1, n_read), ``inputs`` (N, n_in): the input held over each step) and a status record
(``status``: ``'ok'``, ``'nan'`` or ``'error'``, ``message``, ``time_s``).
"""

from __future__ import annotations

import json
import math
import sys

import numpy as np

__all__ = ["input_value", "main"]


def input_value(spec: dict, t_s: float, measured: dict[str, float]) -> float:
    """One input at time ``t_s`` from its spec (keys of ``[[input]]`` in the map).

    ``u = value + gain · (target(t) − measure) − rate_gain · rate`` with the feedback terms
    present only when ``measure`` (or ``rate``) names a variable; ``target(t) = target +
    amplitude · sin(2π t / period_s)``. Without ``measure`` the sine is added to ``value``.
    """
    wave = spec["amplitude"] * math.sin(2.0 * math.pi * t_s / spec["period_s"])
    u = spec["value"]
    if spec.get("measure"):
        u += spec["gain"] * (spec["target"] + wave - measured[spec["measure"]])
    else:
        u += wave
    if spec.get("rate"):
        u -= spec["rate_gain"] * measured[spec["rate"]]
    return u


def _run(spec: dict) -> tuple[dict, dict]:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(spec["fmu"])
    vr = {v.name: v.valueReference for v in md.modelVariables}
    folder = extract(spec["fmu"])
    read = spec["read"]
    read_vr = [vr[n] for n in read]
    inputs = spec["inputs"]
    in_vr = [vr[i["variable"]] for i in inputs]
    feedback = sorted({i[k] for i in inputs for k in ("measure", "rate") if i.get(k)})
    fb_vr = [vr[n] for n in feedback]
    h, steps = float(spec["step_s"]), int(spec["steps"])
    times = np.empty(steps + 1)
    values = np.full((steps + 1, len(read)), np.nan)
    applied = np.full((steps, len(inputs)), np.nan)
    status = {"status": "ok", "message": "", "time_s": None, "steps_done": 0}

    def initialised(name: str, u0: list[float] | None):
        fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=folder,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        names = list(spec["parameters"])
        if names:
            fmu.setReal([vr[n] for n in names], [float(spec["parameters"][n]) for n in names])
        if u0 is not None and in_vr:
            fmu.setReal(in_vr, u0)
        fmu.exitInitializationMode()
        return fmu

    def release(fmu):
        try:
            fmu.terminate()
            fmu.freeInstance()
        except Exception:  # an FMU in error may refuse to terminate: the child ends anyway
            pass

    # The inputs at t = 0 are set in initialisation mode, so that the first step sees them
    # (an FMU may compute its first stage's rates when it leaves initialisation, as 20-sim's
    # does); a controller's inputs need the initial outputs, read from a probe instance.
    # An FMU that may be instantiated only once per process gets no probe: its controller's
    # first inputs are then set after initialisation (and its first step may not see them).
    once = bool(getattr(md.coSimulation, "canBeInstantiatedOnlyOncePerProcess", False))
    u0 = None
    if not fb_vr:
        u0 = [input_value(i, 0.0, {}) for i in inputs]
    elif not once:
        probe = initialised("bgcrane_probe", None)
        measured0 = dict(zip(feedback, probe.getReal(fb_vr), strict=True))
        release(probe)
        u0 = [input_value(i, 0.0, measured0) for i in inputs]
    fmu = initialised("bgcrane_import", u0)
    try:
        times[0] = 0.0
        values[0] = fmu.getReal(read_vr)
        for k in range(steps):
            t = k * h
            measured = dict(zip(feedback, fmu.getReal(fb_vr), strict=True)) if fb_vr else {}
            u = [input_value(i, t, measured) for i in inputs]
            applied[k] = u
            if in_vr:
                fmu.setReal(in_vr, u)
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            times[k + 1] = (k + 1) * h
            values[k + 1] = fmu.getReal(read_vr)
            status["steps_done"] = k + 1
            if (k + 1) % 100 == 0:  # the parent's last word on where a crash happened
                print(f"t {(k + 1) * h!r}", file=sys.stderr, flush=True)
            bad = ~np.isfinite(values[k + 1])
            if bad.any():
                status.update(
                    status="nan",
                    time_s=(k + 1) * h,
                    message=f"'{read[int(np.argmax(bad))]}' is {values[k + 1][bad][0]}",
                )
                break
    except Exception as exc:  # the FMU reported an error status (fmpy raises)
        status.update(
            status="error", time_s=status["steps_done"] * h, message=f"{type(exc).__name__}: {exc}"
        )
    finally:
        release(fmu)
    n = status["steps_done"]
    arrays = {"time_s": times[: n + 1], "values": values[: n + 1], "inputs": applied[:n]}
    return arrays, status


def main(argv: list[str] | None = None) -> int:
    """``SPEC.json OUT`` : run the spec's FMU, write ``OUT.npz`` and ``OUT.json``."""
    spec_path, out = argv if argv is not None else sys.argv[1:]
    with open(spec_path, encoding="utf-8") as f:
        spec = json.load(f)
    runs = []
    for step in spec["steps_s"]:
        one = dict(spec, step_s=step, steps=round(spec["duration_s"] / step))
        arrays, status = _run(one)
        np.savez(f"{out}.{len(runs)}.npz", **arrays)
        runs.append(status)
        with open(f"{out}.json", "w", encoding="utf-8") as f:  # progress survives a later crash
            json.dump(runs, f)
        if status["status"] != "ok":
            break
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
