"""The report's seed audit, kept in the run cache (issue 35): a warm run reads back exactly what
a cold one computed (rows and figure bytes), any input change computes it afresh, and with the
cache off nothing is read or written."""

from __future__ import annotations

import pytest

from bgcrane import paths
from validate.audit import section

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)


@pytest.fixture
def counted(monkeypatch):
    """The audit's two computations, counted."""
    from validate.audit import consequences, seed

    calls = {"audit": 0, "figures": 0}
    run_audit, audit_figures = seed.run_audit, consequences.audit_figures

    def audit(**kw):
        calls["audit"] += 1
        return run_audit(**kw)

    def figures(rows, out, notes=None):
        calls["figures"] += 1
        return audit_figures(rows, out, notes)

    # where the report's audit calls them (validate.audit.section imports both by name)
    monkeypatch.setattr(section, "run_audit", audit)
    monkeypatch.setattr(section, "audit_figures", figures)
    return calls


def test_a_warm_audit_is_the_cold_one(tmp_path, monkeypatch, counted):
    monkeypatch.setenv(paths.RUN_CACHE_ENV, str(tmp_path / "cache"))
    cold_rows, cold_paths = section.run_report_audit(seed=0, folder=tmp_path / "cold")
    assert counted == {"audit": 1, "figures": 1} and cold_paths
    warm_rows, warm_paths = section.run_report_audit(seed=0, folder=tmp_path / "warm")
    assert counted == {"audit": 1, "figures": 1}  # read back, not computed
    assert warm_rows == cold_rows
    assert [p.name for p in warm_paths] == [p.name for p in cold_paths]
    for a, b in zip(cold_paths, warm_paths, strict=True):
        assert a.read_bytes() == b.read_bytes() and b.parent == tmp_path / "warm" / "audit"
    # Another seed (or any changed input: the digest) computes it again.
    monkeypatch.setattr(section, "_digest", lambda seed: "f" * 64)
    section.run_report_audit(seed=0, folder=tmp_path / "other")
    assert counted["audit"] == 2


def test_the_audit_cache_off_computes_every_time(tmp_path, monkeypatch):
    calls = []
    # The count, not the audit, is tested here: a stand-in audit of no rows.
    monkeypatch.setattr(section, "run_audit", lambda **kw: calls.append(kw) or [])
    monkeypatch.setenv(paths.RUN_CACHE_ENV, "off")
    section.run_report_audit(seed=0, folder=tmp_path)
    section.run_report_audit(seed=0, folder=tmp_path)
    assert len(calls) == 2 and not any(tmp_path.rglob("rows.json"))


def test_the_digest_depends_on_the_seed():
    assert section._digest(0) != section._digest(1)
    assert len(section._digest(0)) == 64
