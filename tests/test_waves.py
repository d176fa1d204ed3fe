"""Irregular seas: the JONSWAP spectrum, the shipped RAO table, the synthesized records."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import trapezoid
from scipy.signal import welch

from bgcrane.errors import InputError, ModelFileError
from bgcrane.sea.vessel import IrregularSea, Mount
from bgcrane.sea.waves import default_rao_path, jonswap, load_rao_csv


@pytest.mark.parametrize("gamma", [1.0, 2.0, 3.3, 5.0, 7.0])
def test_jonswap_has_its_significant_wave_height_and_peak(gamma):
    """DNV-RP-C205's JONSWAP: m0 = ∫S dω = Hs²/16 to the accuracy of its normalising factor
    A_γ = 1 − 0.287 ln γ (within 2 % for γ ≤ 7; measured 1.8 % at 7, 2e-6 at 1 and 5), the
    peak at ω_p = 2π/Tp, and S(ω_p) = A_γ γ S_PM(ω_p) with S_PM(ω_p) = (5/16) Hs² e^{−5/4}
    / ω_p (the Pierson-Moskowitz peak, written here from its closed form)."""
    hs, tp = 2.0, 9.0
    w = np.linspace(0.01, 20.0, 400_001)
    s = jonswap(w, hs, tp, gamma)
    assert abs(trapezoid(s, w) / (hs**2 / 16) - 1) < 0.02
    wp = 2 * math.pi / tp
    assert abs(w[np.argmax(s)] - wp) < 1e-3
    s_pm_peak = 5 / 16 * hs**2 * math.exp(-1.25) / wp
    a_gamma = 1 - 0.287 * math.log(gamma)
    assert jonswap(wp, hs, tp, gamma) == pytest.approx(a_gamma * gamma * s_pm_peak, rel=1e-12)


def test_shipped_rao_table_is_the_mss_supply_vessel():
    """The shipped table (converted from MSS's supply.mat by tools/convert_mss_rao.py): 36
    frequencies 0.105-3.14 rad/s, 36 headings every 10°, 6 dofs; heave → 1 m/m for long
    waves (the ship follows the surface), beam-sea roll peaks near its natural period."""
    t = load_rao_csv()
    assert t.rao.shape == (6, 36, 36)
    assert t.omega_rad_s[0] == pytest.approx(0.1047198) and t.omega_rad_s[-1] == pytest.approx(
        math.pi, rel=1e-6
    )
    np.testing.assert_allclose(t.heading_deg, np.arange(36) * 10.0, atol=1e-6)
    assert abs(t.at(np.array([0.105]), 90.0)[2, 0]) == pytest.approx(1.0, abs=0.01)
    roll = np.abs(t.at(t.omega_rad_s, 90.0)[3])
    assert 0.04 < roll.max() < 0.06  # rad per metre of wave


@pytest.fixture(scope="module")
def records():
    """3-hour wave-elevation records of two sea states, two seeds each, at 2 Hz."""
    t = np.arange(0.0, 3 * 3600.0, 0.5)
    out = {}
    for hs, tp in ((2.5, 8.0), (4.0, 11.0)):
        for seed in (0, 1):
            sea = IrregularSea(hs, tp, 90.0, seed=seed)
            eta = np.concatenate([sea.elevation(t[i : i + 20000]) for i in range(0, len(t), 20000)])
            out[(hs, tp, seed)] = (sea, eta)
    return out


def test_synthesized_record_reproduces_its_spectrum(records):
    """The record's own spectrum (Welch, 1024-sample segments) gives Hs = 4 √m0 within 2 %
    and Tp (its peak) within 5 % of the target. A 3-hour record holds ~1300 waves, so m0
    itself varies by ~1/√1300 ≈ 3 % between seeds (Hs by half that; measured ≤ 1.5 %)."""
    for (hs, tp, _), (_, eta) in records.items():
        f, p = welch(eta, fs=2.0, nperseg=1024)
        w, s = 2 * np.pi * f, p / (2 * np.pi)
        assert abs(4 * math.sqrt(trapezoid(s, w)) / hs - 1) < 0.02
        assert abs(2 * math.pi / w[np.argmax(s)] / tp - 1) < 0.05


def test_record_does_not_repeat(records):
    """The component frequencies are random within their bins, so no common period: the
    record one equal-spacing period 2π/Δω later is uncorrelated with itself (an equally
    spaced set would repeat exactly)."""
    sea, _ = records[(2.5, 8.0, 0)]
    dw = (sea.rao.omega_rad_s[-1] - sea.rao.omega_rad_s[0]) / len(sea.omega_rad_s)
    t = np.arange(0.0, 600.0, 0.5)
    a, b = sea.elevation(t), sea.elevation(t + 2 * np.pi / dw)
    assert abs(np.corrcoef(a, b)[0, 1]) < 0.2


def test_irregular_motion_derivatives_are_analytic():
    """ξ̇ and ξ̈ of the six dofs are the derivatives of ξ (central differences, h = 1e-4 s:
    truncation ~1e-9, round-off ~1e-12 of motions of metres), and the sea moves the ship."""
    sea = IrregularSea(2.5, 8.0, 90.0, seed=3)
    h, t = 1e-4, 123.4
    _, xd, xdd = sea.dofs(t)
    xp, xdp, _ = sea.dofs(t + h)
    xm, xdm, _ = sea.dofs(t - h)
    np.testing.assert_allclose(xd, (xp - xm) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(xdd, (xdp - xdm) / (2 * h), atol=1e-7)
    heave = np.array([sea.dofs(s)[0][2] for s in np.arange(0.0, 300.0, 0.5)])
    assert 0.2 < heave.std() < 2.5


@pytest.mark.parametrize(
    "kw,field",
    [
        (dict(hs_m=0.0, tp_s=8.0), "hs_m"),
        (dict(hs_m=-1.0, tp_s=8.0), "hs_m"),
        (dict(hs_m=2.0, tp_s=2.0), "tp_s"),
        (dict(hs_m=2.0, tp_s=60.0), "tp_s"),
        (dict(hs_m=2.0, tp_s=8.0, gamma=9.0), "gamma"),
        (dict(hs_m=2.0, tp_s=8.0, mount=Mount(np.array([60.0, 0.0, 5.0]))), "Mount.position_m"),
    ],
)
def test_bad_sea_state_is_named(kw, field):
    """Hs ≤ 0, a Tp outside the table's frequencies, γ outside DNV's range, a mount off the
    ship: an InputError naming the field."""
    with pytest.raises(InputError, match=field):
        IrregularSea(**kw)


def _table_with(tmp_path, edit) -> str:
    lines = default_rao_path().read_text().splitlines()
    path = tmp_path / "rao.csv"
    path.write_text("\n".join(edit(lines)) + "\n")
    return str(path)


@pytest.mark.parametrize(
    "edit,match",
    [
        (lambda ls: [*ls[:10], ls[10].rsplit(",", 1)[0] + ",nan", *ls[11:]], "row .* phase_rad"),
        (lambda ls: ls[:10] + ls[11:], "grid is incomplete"),
        (lambda ls: [*ls[:6], ls[6].replace(",0.1047198,", ",-0.1047198,"), *ls[7:]],
         "omega_rad_s"),
        (lambda ls: [ln if not ln.startswith("roll,") else ",".join(
            [*ln.split(",")[:3], str(float(ln.split(",")[3]) * 57.3), ln.split(",")[4]])
            for ln in ls], "degrees"),
        (lambda ls: ["dof,heading,omega,amp,phase", *ls[6:]], "header"),
    ],
)  # fmt: skip
def test_bad_rao_file_is_named(tmp_path, edit, match):
    """A malformed RAO CSV (a NaN, a missing row, a negative frequency, roll in degrees, a
    wrong header) is a ModelFileError naming the file and the row or field."""
    path = _table_with(tmp_path, edit)
    with pytest.raises(ModelFileError, match=match) as info:
        load_rao_csv(path)
    assert "rao.csv" in str(info.value)


def test_a_table_is_read_once_per_file_and_bytes(tmp_path):
    """load_rao_csv parses a file once per process (the AHC sweep builds eight seas on the
    shipped table): the same path and bytes give the same, read-only table; changed bytes
    are read again."""
    first = load_rao_csv()
    assert load_rao_csv(default_rao_path()) is first
    with pytest.raises(ValueError, match="read-only"):
        first.rao[0, 0, 0] = 0.0
    path = tmp_path / "rao.csv"
    path.write_bytes(default_rao_path().read_bytes())
    copy = load_rao_csv(path)
    assert copy is not first and np.array_equal(copy.rao, first.rao)
    lines = path.read_text().splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("heave,"))
    dof, heading, omega, amp, phase = lines[k].split(",")
    lines[k] = ",".join([dof, heading, omega, repr(float(amp) + 0.25), phase])
    path.write_text("\n".join(lines) + "\n")
    changed = load_rao_csv(path)
    assert changed is not copy and not np.array_equal(changed.rao, copy.rao)
