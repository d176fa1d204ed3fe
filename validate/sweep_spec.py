"""What ``validate sweep`` reads and checks before it runs anything: the spec's values per
case (:func:`variables`), its batches of consecutive cases (:func:`batches`, sized by
:func:`batch_size`), the spec's JSON form that travels to the workers and into the store
(:func:`_spec_json`, :func:`_spec_from_json`), the ``--scheduler`` and ``--view`` arguments
(:func:`check_scheduler`, :func:`view_case`) and the sweep extra's libraries
(:func:`_require`). Reading the TOML file and checking its cases are
:mod:`bgcrane.offshore.operability`'s (``load_spec``, ``check_cases``).
"""

from __future__ import annotations

import importlib.util
import json
import math
import re

from bgcrane.errors import EngineError, InputError
from bgcrane.offshore.operability import QUANTITIES, Criterion, SweepSpec

__all__ = ["INLINE", "batch_size", "batches", "check_scheduler", "variables", "view_case"]

#: ``--scheduler inline``: every case in this process, no Dask (debugging, the reference run).
INLINE = "inline"
#: The compute a task should carry [s]: Dask's cost per task is a few ms (scheduling,
#: serialising the batch's results, the round trip: measured by benchmarks/run.py), so this
#: keeps it well below 5 %, with batches small enough to spread a short study's cases.
TARGET_BATCH_S = 0.5
#: A case's cost before measuring [s per RK4 step, s per case]: the crane with winch and AHC
#: on this project's 2-core machine (benchmarks/README.md), and the sea's set-up.
STEP_S_ESTIMATE = 1.3e-6
CASE_SETUP_S = 0.1
#: Values of the store beside the quantities and margins: the case's verdict, the governing
#: criterion, the sea's seed, whether it failed (diverged or refused by the model), and this
#: machine's clock (``wall_s``, ``compile_s``: kept in the store and the report, not in
#: results.zarr).
EXTRA = ("workable", "governing", "seed", "failed")
TIMING = ("wall_s", "compile_s")


def variables(spec) -> list[str]:
    """The store's per-case values: the quantities, each criterion's margin, :data:`EXTRA`."""

    return [*QUANTITIES, *(f"margin_{c.quantity}" for c in spec.criteria), *EXTRA]


def batch_size(spec) -> int:
    """Cases per task: the spec's ``batch_cases``, else enough for :data:`TARGET_BATCH_S`."""
    if spec.batch_cases:
        return int(spec.batch_cases)
    case_s = spec.steps * STEP_S_ESTIMATE + CASE_SETUP_S
    return max(1, min(spec.size, math.ceil(TARGET_BATCH_S / case_s)))


def batches(spec, size: int | None = None) -> list[tuple[int, int]]:
    """The batches [lo, hi) of consecutive case indices (every one ``size`` long but the
    last); the same for any number of workers, so a resumed sweep meets its own chunks."""
    size = batch_size(spec) if size is None else int(size)
    return [(lo, min(lo + size, spec.size)) for lo in range(0, spec.size, size)]


def _spec_from_json(text: str):

    d = json.loads(text)
    axes = {
        a: tuple(tuple(v) if isinstance(v, list) else v for v in vals)
        for a, vals in d["axes"].items()
    }
    crit = tuple(Criterion(q, float(lim), kind, label) for q, kind, lim, label in d["criteria"])
    return SweepSpec(
        name=d["name"],
        axes=axes,
        duration_s=d["duration_s"],
        dt_s=d["dt_s"],
        settle_s=d["settle_s"],
        stride=d["stride"],
        seed=d["seed"],
        wire_law=d["wire_law"],
        criteria=crit,
        batch_cases=d["batch_cases"],
    )


def _spec_json(spec) -> str:
    d = spec.canonical()
    d["name"] = spec.name
    d["batch_cases"] = spec.batch_cases
    d["criteria"] = [[c.quantity, c.kind, c.limit, c.label] for c in spec.criteria]
    return json.dumps(d, sort_keys=True)


#: A scheduler's address as ``--scheduler`` takes it: ``tcp://`` or ``ws://`` (or no
#: scheme: tcp), a host name, IPv4 or [IPv6] address, and a port. TLS and UCX need settings
#: this command does not take (distributed raised TypeError for them).
_ADDRESS = re.compile(
    r"(?:(?:tcp|ws)://)?(?:\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9][A-Za-z0-9.-]{0,252}):(?P<port>[0-9]{1,5})"
)


def check_scheduler(address: str) -> str:
    """The address, if ``--scheduler`` can take it (:data:`INLINE` or ``[tcp://]HOST:PORT``,
    ``ws://HOST:PORT``), checked before any connection.

    Raises:
        InputError: naming ``--scheduler`` and the address.
    """

    m = _ADDRESS.fullmatch(address) if isinstance(address, str) else None
    if address != INLINE and not (m and 1 <= int(m["port"]) <= 65535):
        raise InputError(
            "--scheduler", f"'{INLINE}' or a Dask scheduler's tcp://HOST:PORT", repr(address)
        )
    return address


def _require(modules) -> None:
    """EngineError naming the extra when one of the sweep's libraries is not installed."""

    missing = [m for m in modules if importlib.util.find_spec(m) is None]
    if missing:
        raise EngineError(
            "dask",
            f"validate sweep needs {', '.join(missing)}: pip install -e '.[sweep]' (the sweep "
            "extra: Dask's distributed, xarray, zarr)",
        )


def view_case(spec, value) -> int:
    """``--view CASE``'s case index, checked against the study (before anything runs).

    Raises:
        InputError: not an integer index of one of the study's cases.
    """

    try:
        index = int(str(value), 10)
    except ValueError:
        index = -1
    if not 0 <= index < spec.size:
        raise InputError(
            "--view", f"a case index of this study, 0 to {spec.size - 1}", repr(str(value))
        )
    return index
