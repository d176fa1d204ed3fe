"""Sea states and vessel response: the JONSWAP spectrum and RAO tables (amplitude, phase)."""

from __future__ import annotations

import csv
import hashlib
import io
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bgcrane.errors import InputError, ModelFileError
from bgcrane.paths import data_path

__all__ = ["RaoTable", "default_rao_path", "jonswap", "load_rao_csv"]

#: Degrees of freedom of an RAO table, in order; translations per metre of wave amplitude
#: [m/m], rotations [rad/m].
RAO_DOFS = ("surge", "sway", "heave", "roll", "pitch", "yaw")
#: The CSV header of an RAO table (one row per dof, heading and frequency).
RAO_COLUMNS = ("dof", "heading_deg", "omega_rad_s", "amplitude", "phase_rad")


def default_rao_path() -> Path:
    """The shipped RAO table: MSS's supply vessel (MIT; ``models/vessels/README.md``)."""
    return data_path("vessels", "mss_supply_rao.csv")


#: JONSWAP's scale (5/16) Hs² ωp⁴ (:func:`jonswap`) must lie within SCALE_MIN to
#: 1 / SCALE_MIN: far beyond any sea (Hs 1 m, Tp 10 s give 0.05), near enough that the
#: spectrum stays a finite, nonzero float.
SCALE_MIN = 1e-250


def jonswap(omega_rad_s, hs_m: float, tp_s: float, gamma: float = 3.3) -> np.ndarray:
    """The JONSWAP spectrum in DNV-RP-C205's form (section 3.5.5), S(ω) [m² s / rad].

    S(ω) = A_γ S_PM(ω) γ^exp(−½ ((ω − ω_p) / (σ ω_p))²), with the Pierson-Moskowitz
    S_PM(ω) = (5/16) Hs² ω_p⁴ ω⁻⁵ exp(−(5/4) (ω / ω_p)⁻⁴), ω_p = 2π / Tp, the normalising
    factor A_γ = 1 − 0.287 ln γ, and σ = 0.07 for ω ≤ ω_p, 0.09 above.

    Args:
        omega_rad_s: wave frequencies [rad/s], > 0.
        hs_m: significant wave height [m], > 0.
        tp_s: peak period [s], > 0.
        gamma: peak enhancement factor, 1 ≤ γ ≤ 7 (DNV's range; 1 is Pierson-Moskowitz).

    Raises:
        InputError: a value outside those ranges; an Hs and Tp whose scale (5/16) Hs² ωp⁴ is
            beyond 1e±250 (:data:`SCALE_MIN`), or whose spectrum is not finite at ω, or is
            0 at every ω (all far below the peak: ``IrregularSea`` divided 0 by 0 and went on
            with no waves).
    """
    if not (hs_m > 0.0 and math.isfinite(hs_m)):
        raise InputError("hs_m", "a significant wave height > 0 [m]", hs_m)
    if not (tp_s > 0.0 and math.isfinite(tp_s)):
        raise InputError("tp_s", "a peak period > 0 [s]", tp_s)
    if not (1.0 <= gamma <= 7.0):
        raise InputError("gamma", "a peak enhancement factor in [1, 7] (DNV-RP-C205)", gamma)
    w = np.asarray(omega_rad_s, dtype=float)
    if np.any(w <= 0.0):
        raise InputError("omega_rad_s", "frequencies > 0 [rad/s]", w.min())
    wp = 2.0 * math.pi / tp_s
    # JONSWAP's scale (5/16) Hs² ωp⁴ (as below, the same bits): Hs = 1e200 or Tp = 1e-100
    # raise OverflowError in float **, Tp = 1e100 makes it 0 (no waves at all, silently).
    try:
        scale = 5.0 / 16.0 * hs_m**2 * wp**4
    except OverflowError:
        scale = math.inf
    if not SCALE_MIN <= scale <= 1.0 / SCALE_MIN:
        raise InputError(
            "hs_m, tp_s",
            "a sea state whose scale (5/16) Hs² ωp⁴ lies within 1e-250 to 1e250",
            (hs_m, tp_s),
        )
    with np.errstate(over="ignore", under="ignore"):  # their limits (inf, 0) are the values
        s_pm = 5.0 / 16.0 * hs_m**2 * wp**4 * w**-5 * np.exp(-1.25 * (w / wp) ** -4)
        sigma = np.where(w <= wp, 0.07, 0.09)
        s = (
            (1.0 - 0.287 * math.log(gamma))
            * s_pm
            * gamma ** np.exp(-0.5 * ((w - wp) / (sigma * wp)) ** 2)
        )
    if not np.all(np.isfinite(s)):
        raise InputError("hs_m, tp_s", "a sea state whose spectrum is finite", (hs_m, tp_s))
    if w.size and not np.any(s > 0.0):  # the frequencies all far below the peak: S underflows
        raise InputError(
            "tp_s",
            f"a peak period whose spectrum is not 0 at every frequency given ({w.min():g} to "
            f"{w.max():g} rad/s; its peak is at {wp:g} rad/s)",
            tp_s,
        )
    return s


@dataclass(frozen=True)
class RaoTable:
    """Motion RAOs of a vessel at zero speed: complex response per metre of wave amplitude.

    Attributes:
        path: where it was read from.
        omega_rad_s: frequencies [rad/s], increasing, shape (nw,).
        heading_deg: wave headings relative to the ship [deg] in [0, 360), increasing,
            shape (nh,), in the table's convention (MSS's: 0 following sea, 90 beam sea,
            180 head sea).
        rao: complex RAOs, amplitude · e^{i phase}, shape (6, nh, nw) ([m/m] translations,
            [rad/m] rotations, :data:`RAO_DOFS` order).
    """

    path: str
    omega_rad_s: np.ndarray
    heading_deg: np.ndarray
    rao: np.ndarray

    def at(self, omega_rad_s: np.ndarray, heading_deg: float) -> np.ndarray:
        """The RAOs at frequencies ω and one heading, shape (6, len(ω)): real and imaginary
        parts interpolated linearly (as MSS's ``waveMotionRAO`` does, which avoids phase
        unwrapping), periodic in heading.

        Raises:
            InputError: a frequency outside the table's range, a heading NaN or infinite.
        """
        w = np.asarray(omega_rad_s, dtype=float)
        lo, hi = float(self.omega_rad_s[0]), float(self.omega_rad_s[-1])
        if np.any(w < lo) or np.any(w > hi):
            raise InputError(
                "omega_rad_s",
                f"frequencies within the RAO table's [{lo:g}, {hi:g}] rad/s",
                f"[{w.min():g}, {w.max():g}]",
            )
        if not math.isfinite(heading_deg):
            raise InputError("heading_deg", "a finite heading [deg]", heading_deg)
        h = np.concatenate([self.heading_deg, [self.heading_deg[0] + 360.0]])
        beta = float(heading_deg) % 360.0
        k = int(np.searchsorted(h, beta, side="right") - 1)
        frac = (beta - h[k]) / (h[k + 1] - h[k])
        table = np.concatenate([self.rao, self.rao[:, :1]], axis=1)
        at_heading = (1.0 - frac) * table[:, k] + frac * table[:, k + 1]  # (6, nw)
        re = np.array([np.interp(w, self.omega_rad_s, r.real) for r in at_heading])
        im = np.array([np.interp(w, self.omega_rad_s, r.imag) for r in at_heading])
        return re + 1j * im


def load_rao_csv(path: str | os.PathLike | None = None) -> RaoTable:
    """Read an RAO table from CSV (:data:`RAO_COLUMNS`: ``dof`` one of :data:`RAO_DOFS`,
    ``heading_deg`` in [0, 360), ``omega_rad_s`` > 0, ``amplitude`` ≥ 0 [m/m or rad/m],
    ``phase_rad``), one row for every dof × heading × frequency of one grid.

    Args:
        path: the CSV file; None reads :func:`default_rao_path`.

    Returns:
        the :class:`RaoTable`; the same object again for a file with the same path and bytes
        (read once per process; its arrays are read-only).

    Raises:
        ModelFileError: missing columns, a non-number or NaN, an unknown dof, a negative
            amplitude or frequency, a grid with a heading or frequency missing for some dof,
            a rotational amplitude that looks like degrees (> 1 rad per metre of wave), a
            point (dof, heading, frequency) given twice, a file not UTF-8 or not CSV; the
            message names the file, the row and the field.
    """
    path = default_rao_path() if path is None else Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ModelFileError(path, f"cannot read the RAO table: {exc.strerror}") from None
    # A table read before (the same file, the same bytes) is that table again: its arrays
    # are read-only, so sharing it is safe; parsing the shipped one takes ~0.1 s.
    key = (str(path), hashlib.sha256(raw).hexdigest())
    table = _RAO_TABLES.get(key)
    if table is None:
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ModelFileError(
                path, f"not UTF-8 ({exc.reason})", element=f"byte {exc.start}"
            ) from None
        table = _parse_rao_csv(path, text)
        for array in (table.omega_rad_s, table.heading_deg, table.rao):
            array.flags.writeable = False
        _RAO_TABLES[key] = table
    return table


#: The RAO tables read in this process, by (path, SHA-256 of the file's bytes).
_RAO_TABLES: dict[tuple[str, str], RaoTable] = {}


def _parse_rao_csv(path: Path, text: str) -> RaoTable:
    """:func:`load_rao_csv`'s table from the file's text (see there)."""
    with io.StringIO(text, newline="") as fh:
        try:
            rows = list(csv.reader(line for line in fh if not line.startswith("#")))
        except csv.Error as exc:  # a field beyond csv's limit (131 072 characters), ...
            raise ModelFileError(path, f"not a CSV table: {exc}") from None
    if not rows or tuple(c.strip() for c in rows[0]) != RAO_COLUMNS:
        raise ModelFileError(path, f"expected the header {','.join(RAO_COLUMNS)}", element="row 1")
    entries = {}

    def bad(what: str, where: str, value) -> ModelFileError:
        return ModelFileError(path, what, element=where, value=value)

    for i, row in enumerate(rows[1:], start=2):
        if len(row) != len(RAO_COLUMNS):
            raise bad("expected 5 fields", f"row {i}", row)
        dof = row[0].strip()
        if dof not in RAO_DOFS:
            raise ModelFileError(
                path, f"dof must be one of {RAO_DOFS}", element=f"row {i}", value=dof
            )
        vals = []
        for name, text in zip(RAO_COLUMNS[1:], row[1:], strict=True):
            try:
                x = float(text)
            except ValueError:
                raise ModelFileError(
                    path, "expected a number", element=f"row {i} {name}", value=text
                ) from None
            if not math.isfinite(x):
                raise ModelFileError(
                    path, "expected a finite number", element=f"row {i} {name}", value=text
                )
            vals.append(x)
        heading, omega, amp, phase = vals
        checks = (
            (0.0 <= heading < 360.0, "heading_deg", "a heading in [0, 360) deg"),
            (omega > 0.0, "omega_rad_s", "a frequency > 0 rad/s"),
            (amp >= 0.0, "amplitude", "an amplitude >= 0"),
            (
                RAO_DOFS.index(dof) < 3 or amp <= 1.0,
                "amplitude",
                "a rotational RAO in rad per metre of wave (<= 1; degrees?)",
            ),
        )
        for ok, name, what in checks:
            if not ok:
                value = {"heading_deg": heading, "omega_rad_s": omega}.get(name, amp)
                raise ModelFileError(
                    path, f"expected {what}", element=f"row {i} {name}", value=value
                )
        if (dof, heading, omega) in entries:
            raise ModelFileError(
                path,
                "a point given twice (dof, heading_deg, omega_rad_s)",
                element=f"row {i}",
                value=row,
            )
        entries[(dof, heading, omega)] = amp * complex(math.cos(phase), math.sin(phase))
    headings = sorted({k[1] for k in entries})
    omegas = sorted({k[2] for k in entries})
    rao = np.zeros((6, len(headings), len(omegas)), dtype=complex)
    for d, dof in enumerate(RAO_DOFS):
        for j, h in enumerate(headings):
            for k, w in enumerate(omegas):
                if (dof, h, w) not in entries:
                    raise ModelFileError(
                        path,
                        "the grid is incomplete: every dof needs every heading and frequency",
                        element=f"dof {dof}, heading_deg {h:g}, omega_rad_s {w:g}",
                    )
                rao[d, j, k] = entries[(dof, h, w)]
    if len(omegas) < 2 or len(headings) < 1:
        raise ModelFileError(path, "expected at least 2 frequencies and 1 heading")
    return RaoTable(str(path), np.array(omegas), np.array(headings), rao)
