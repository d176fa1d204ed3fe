"""Nothing computed twice (issue 35): the hydraulic lift's run, which the ``hydraulics`` stage
and the ``crane_hydraulic_lift`` rollout both read, is computed once per ``validate`` run,
before the workers start, whatever the number of jobs. Counted through the run log hook
(``BGCRANE_RUN_LOG``: one line per computation, from whichever process computes it)."""

from __future__ import annotations

import os

import pytest

import bgcrane
from bgcrane import paths, scenarios
from validate import runner
from validate.results.model_run import RunOptions

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)


def _reader(run, model, opts, fig_dir):
    run.data.setdefault("efforts_rows", []).append(len(scenarios.hydraulic_lift_run()["t"]))


@pytest.mark.parametrize("jobs", [1, 2])
def test_two_jobs_never_compute_the_same_hydraulic_run(tmp_path, monkeypatch, jobs):
    log = tmp_path / "runs.log"
    monkeypatch.setenv(scenarios.RUN_LOG_ENV, str(log))
    monkeypatch.setenv(paths.RUN_CACHE_ENV, "off")  # no disk cache to share through
    scenarios.hydraulic_lift_run.cache_clear()
    # The two readers stand for the stages (their own checks cost seconds and are tested
    # elsewhere); what is counted is the run they both read.
    monkeypatch.setattr(runner, "_hydraulics", _reader)
    monkeypatch.setattr(
        runner, "_rollouts", lambda run, m, o, f, scenarios=None: _reader(run, m, o, f)
    )
    monkeypatch.setattr(
        runner,
        "STAGES",
        [(n, runner._hydraulics if n == "hydraulics" else fn) for n, fn in runner.STAGES],
    )
    jobs_list = [(0, "hydraulics", None, 40.0), (0, "rollouts", "crane_hydraulic_lift", 40.0)]
    monkeypatch.setattr(runner, "_jobs_for", lambda targets, opts: list(jobs_list))
    model = bgcrane.load("crane")
    targets = [(model, str(bgcrane.model_path("crane", "mjcf")), True)]
    opts = RunOptions(quiet=True, jobs=jobs, figures=False)
    runs, _, _ = runner.run_all(targets, opts, None, audit=False)
    assert runs[0].data["efforts_rows"] == [12001, 12001]  # both jobs read the run
    lines = log.read_text(encoding="utf-8").splitlines()
    assert len(lines) == 1, lines
    assert lines[0].split()[-1] == str(os.getpid())  # computed here, before the workers
    assert "shared: hydraulic lift run" in runs[0].timings_s
    scenarios.hydraulic_lift_run.cache_clear()


def test_a_run_without_a_hydraulic_job_computes_none(tmp_path, monkeypatch):
    log = tmp_path / "runs.log"
    monkeypatch.setenv(scenarios.RUN_LOG_ENV, str(log))
    model = bgcrane.load("pendulum")
    jobs = [(0, "static", None, 0.3), (0, "rollouts", "pendulum_swing", 1.0)]
    assert runner.shared_work(jobs, [(model, None, True)]) == {}
    assert not log.exists()
