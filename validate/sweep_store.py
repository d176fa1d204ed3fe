"""The sweep's storage (zarr, xarray): ``OUT/cases.zarr``, written batch by batch as the cases
finish (its (case, value) array, one chunk per batch, then the batch's ``done`` flags: two
small files per batch, so that an interrupted sweep keeps every batch written), and the labelled
:class:`xarray.Dataset` of the results (:func:`open_results`; ``OUT/results.zarr`` once every
case is done, with no clock in it, so that two sweeps of one spec write identical bytes).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

from bgcrane.errors import ReportError
from bgcrane.offshore.operability import AXES, QUANTITIES

from .sweep_spec import TIMING, _spec_from_json, _spec_json, batches, variables

__all__ = ["MANIFEST", "REPORT", "RESULTS", "STORE", "open_results"]

STORE, RESULTS, MANIFEST, REPORT = "cases.zarr", "results.zarr", "sweep.json", "report.html"


def _create_store(path: Path, spec, size: int):
    """``values`` (case, value) float64 in chunks of one batch's rows (column names in
    ``attrs['variables']``), ``done`` (case,) uint8: two files per batch."""
    import zarr

    names = [*variables(spec), *TIMING]
    g = zarr.open_group(str(path), mode="w-")
    g.create_array(
        "values",
        shape=(spec.size, len(names)),
        chunks=(size, len(names)),
        dtype="f8",
        fill_value=math.nan,
    )
    g.create_array("done", shape=(spec.size,), chunks=(size,), dtype="u1", fill_value=0)
    g.attrs.update(
        digest=spec.digest(), spec=_spec_json(spec), batch_cases=size, errors=[], variables=names
    )
    return g


def _columns(g) -> dict[str, np.ndarray]:
    """The store's values by name, each (case,)."""
    table = np.asarray(g["values"][:])
    return {name: table[:, j] for j, name in enumerate(g.attrs["variables"])}


def _open_store(path: Path, spec):
    import zarr

    try:
        g = zarr.open_group(str(path), mode="r+")
        digest = g.attrs["digest"]
    except Exception as exc:
        raise ReportError(f"{path}: not a sweep store to resume ({type(exc).__name__})") from None
    if digest != spec.digest():
        raise ReportError(
            f"{path}: made by another spec (its axes, duration, step, seed or criteria "
            "differ); --resume continues the same study only"
        )
    return g


def _done_mask(g, spec) -> np.ndarray:
    """The finished cases; a chunk that cannot be read (a write cut off) counts as not done."""
    size = int(g.attrs["batch_cases"])
    done = np.zeros(spec.size, bool)
    arr = g["done"]
    for lo, hi in batches(spec, size):
        try:
            done[lo:hi] = np.asarray(arr[lo:hi]) == 1
        except Exception:
            continue
    return done


def _write_batch(g, res: dict) -> None:
    lo, hi = res["lo"], res["hi"]
    names = g.attrs["variables"]
    g["values"][lo:hi] = np.column_stack([np.asarray(res["values"][k], float) for k in names])
    if res["errors"]:
        g.attrs["errors"] = [*g.attrs.get("errors", []), *res["errors"]]
    g["done"][lo:hi] = 1  # last: a batch is done only once all its values are stored


def open_results(out: str | os.PathLike):
    """The labelled results of a sweep folder as an :class:`xarray.Dataset`: one dimension
    per axis of :data:`bgcrane.offshore.operability.AXES` (``pose`` labelled
    ``"slew,luff,knuckle"``, its angles in ``pose_rad``), a variable per quantity and margin,
    ``workable`` (bool), ``governing`` (the criterion's index, labels in ``attrs['criteria']``),
    ``seed``, ``failed``, ``done`` (False where an unfinished sweep has no result yet).

    Reads ``results.zarr`` when the sweep finished, else assembles the store (cases.zarr).
    """
    import xarray as xr

    out = Path(out)
    if (out / RESULTS).exists():
        return xr.open_zarr(out / RESULTS, consolidated=False).load()
    spec = _spec_from_json(_read_attrs(out / STORE)["spec"])
    import zarr

    g = zarr.open_group(str(out / STORE), mode="r")
    cols = _columns(g)
    return _dataset(spec, {k: cols[k] for k in variables(spec)}, _done_mask(g, spec))


def _read_attrs(path: Path) -> dict:
    import zarr

    try:
        return zarr.open_group(str(path), mode="r").attrs.asdict()
    except Exception as exc:
        raise ReportError(f"{path}: not a sweep store ({type(exc).__name__})") from None


def _dataset(spec, flat: dict, done: np.ndarray):
    """The labelled Dataset of flat per-case arrays (C order over the axes)."""
    import xarray as xr

    shape = spec.shape
    dims = list(AXES)
    coords = {a: list(spec.axes[a]) for a in AXES if a != "pose"}
    coords["pose"] = np.array([",".join(f"{x:g}" for x in p) for p in spec.axes["pose"]], object)
    coords["pose_rad"] = (("pose", "joint"), np.array(spec.axes["pose"], float))
    coords["joint"] = np.array(["slew", "luff", "knuckle"], object)
    data = {}
    for name, vals in flat.items():
        arr = np.asarray(vals, float).reshape(shape)
        if name == "workable":
            arr = arr == 1.0
        elif name == "governing":
            arr = np.where(np.isnan(arr), -1, arr).astype(np.int16)
        elif name == "seed":
            arr = np.where(np.isnan(arr), 0, arr).astype(np.uint64)
        elif name == "failed":
            arr = arr == 1.0
        attrs = {}
        if name in QUANTITIES:
            attrs = {"long_name": QUANTITIES[name][0], "units": QUANTITIES[name][1]}
        data[name] = (dims, arr, attrs)
    data["done"] = (dims, np.asarray(done, bool).reshape(shape))
    ds = xr.Dataset(data, coords=coords)
    for a in AXES:
        ds[a].attrs.update(long_name=AXES[a][0], units=AXES[a][1])
    ds.attrs.update(
        name=spec.name,
        spec=_spec_json(spec),
        digest=spec.digest(),
        criteria=json.dumps([c.label for c in spec.criteria]),
        criteria_quantities=json.dumps([c.quantity for c in spec.criteria]),
    )
    return ds
