"""validate's progress (issue 35, item 5): on a terminal one line rewritten in place (jobs done
of the total, elapsed, a cost-weighted estimate of the time left); on a pipe plain lines, one
per finished job; nothing with --quiet. Driven from the parent process as the jobs finish."""

from __future__ import annotations

import fcntl
import io
import os
import pty
import re
import select
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from validate import runner
from validate.results.model_run import ModelRun, RunOptions
from validate.runner import JobProgress

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

ROOT = Path(__file__).resolve().parent.parent

JOBS = [
    (0, "static", None, 0.3),
    (0, "rollouts", "crane_lift", 4.6),
    (0, "hydraulics", None, 40.0),
    (-1, "audit", None, 6.0),
]


def _label(job):
    return "seed-formula audit" if job[1] == "audit" else f"crane: {job[1]}"


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def _pty(columns=120):
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, columns, 0, 0))
    return master, slave


def _drain(fd, wait=0.0) -> bytes:
    out = b""
    while select.select([fd], [], [], wait)[0]:
        try:
            data = os.read(fd, 65536)
        except OSError:  # the other end closed
            break
        if not data:
            break
        out += data
        wait = 0.0
    return out


# ---------------------------------------------------------------------------- the estimate
def test_the_estimate_starts_from_the_cost_table_shared_by_the_workers():
    clock = FakeClock()
    p = JobProgress(JOBS, _label, workers=2, enabled=False, clock=clock).begin()
    assert p.running() == JOBS[:2]  # the workers take the jobs in the order given
    assert p.left_s() == pytest.approx(max(sum(j[3] for j in JOBS) / 2, 40.0))


def test_the_estimate_is_weighted_by_cost_not_a_count_of_jobs():
    """Two jobs of four left either way; the heavy one left makes the estimate long."""
    light, heavy = [(0, "a", None, 1.0), (0, "b", None, 1.0)], [(0, "c", None, 40.0)]
    clock = FakeClock()
    p = JobProgress(light + heavy + [(0, "d", None, 1.0)], _label, clock=clock).begin()
    for job in light:
        clock.t += 1.0
        p.done(job, 1.0)
    heavy_left = p.left_s()
    q = JobProgress(heavy + light + [(0, "d", None, 1.0)], _label, clock=FakeClock()).begin()
    q.clock.t += 40.0
    q.done(heavy[0], 40.0)
    q.clock.t += 1.0
    q.done(light[0], 1.0)
    assert heavy_left == pytest.approx(41.0)  # measured at the table's pace: scale 1
    assert q.left_s() == pytest.approx(2.0)


def test_the_estimate_scales_with_how_long_the_jobs_really_take():
    clock = FakeClock()
    jobs = [(0, f"j{i}", None, 10.0) for i in range(4)]
    p = JobProgress(jobs, _label, clock=clock).begin()
    clock.t += 30.0
    p.done(jobs[0], 30.0)  # three times the table
    k = (30.0 + JobProgress.PRIOR_S) / (10.0 + JobProgress.PRIOR_S)
    assert p.left_s() == pytest.approx(3 * 10.0 * k)
    clock.t += 5.0  # the running job has run 5 s of its scaled cost
    assert p.left_s() == pytest.approx(3 * 10.0 * k - 5.0)


def test_a_slow_machine_shows_before_the_first_job_finishes():
    clock = FakeClock()
    jobs = [(0, "a", None, 10.0), (0, "b", None, 10.0)]
    p = JobProgress(jobs, _label, clock=clock).begin()
    clock.t += 9.0
    assert p.left_s() == pytest.approx(11.0)  # the table: 10 + 10, 9 s run
    clock.t += 21.0  # 30 s on a 10-s job: the one waiting will take longer than 10 s too
    assert p.left_s() == pytest.approx(10.0 * (30.0 + 10.0) / (10.0 + 10.0))


# ---------------------------------------------------------------------------- a pipe
def _plain_run(stream, jobs=JOBS, workers=2):
    with JobProgress(jobs, _label, workers=workers, stream=stream).begin() as p:
        for job in jobs:
            p.done(job, 1.25, failed=job[1] == "hydraulics")


def test_on_a_pipe_one_plain_line_per_finished_job():
    read, write = os.pipe()
    with os.fdopen(write, "w") as stream:
        assert not stream.isatty()
        _plain_run(stream)
    with os.fdopen(read, "rb") as f:
        raw = f.read()
    assert b"\r" not in raw and b"\x1b" not in raw
    lines = raw.decode().splitlines()
    assert lines[0].startswith("validate: 0/4 jobs in 2 processes; ~")
    assert len(lines) == 1 + len(JOBS)
    assert lines[1].startswith("validate: 1/4 crane: static done (1.2 s); ")
    assert "validate: 3/4 crane: hydraulics FAILED (1.2 s); " in lines[3]
    assert lines[4].startswith("validate: 4/4 seed-formula audit done (1.2 s); ")
    assert all(re.search(r"\d\d:\d\d elapsed, ~\d\d:\d\d left$", x) for x in lines[1:])


def test_quiet_prints_nothing():
    stream = io.StringIO()
    with JobProgress(JOBS, _label, stream=stream, enabled=False).begin(ticker=True) as p:
        for job in JOBS:
            p.done(job, 1.0)
    assert stream.getvalue() == ""


# ---------------------------------------------------------------------------- a terminal
def test_on_a_terminal_one_line_updated_in_place():
    master, slave = _pty()
    stream = os.fdopen(slave, "w")
    try:
        assert stream.isatty()
        out = b""
        with JobProgress(JOBS, _label, workers=2, stream=stream).begin() as p:
            for job in JOBS:
                p.done(job, 1.0)
                out += _drain(master)
        stream.flush()
        out += _drain(master, wait=0.5)
    finally:
        stream.close()
        os.close(master)
    text = out.decode()
    assert "\x1b" not in text  # no escape codes: a carriage return rewrites the line
    assert text.count("\r") > len(JOBS)
    body = text.replace("\r\n", "\n")  # the terminal's own newline
    assert body.endswith("\n") and body.count("\n") == 1  # one line, ended once at the close
    updates = [u.rstrip() for u in body.rstrip("\n").split("\r") if u.strip()]
    assert updates[0].startswith("validate: 0/4 jobs, 00:00 elapsed")
    assert "running crane: static, crane: rollouts" in updates[1]
    assert re.search(r"~\d\d:\d\d left", updates[1])
    assert re.fullmatch(r"validate: 4/4 jobs, \d\d:\d\d elapsed", updates[-1])
    assert all(len(u) < 120 for u in updates)  # trimmed to the terminal: no wrapped line


def test_on_a_terminal_the_line_moves_on_while_a_job_runs():
    """The single-process path's ticker refreshes the line every second (the pool's path
    calls tick() on each second's timeout)."""
    master, slave = _pty(columns=40)
    stream = os.fdopen(slave, "w")
    try:
        p = JobProgress(JOBS[:1], _label, stream=stream).begin(ticker=True)
        out = _drain(master, wait=0.2)
        time.sleep(1.3)
        out += _drain(master)
        p.done(JOBS[0], 1.5)
        p.close()
        out += _drain(master, wait=0.5)
    finally:
        stream.close()
        os.close(master)
    updates = [u.rstrip() for u in out.decode().split("\r") if u.strip()]
    assert sum(u.startswith("validate: 0/1 jobs") for u in updates) >= 3  # 2 + a tick
    assert all(len(u) <= 39 for u in updates)
    assert updates[-1] == "validate: 1/1 jobs, 00:01 elapsed"


def test_on_a_terminal_an_error_ends_the_line_before_its_traceback():
    """--debug: a stage's exception leaves the line, and the traceback starts on its own."""
    master, slave = _pty()
    stream = os.fdopen(slave, "w")
    try:
        with pytest.raises(RuntimeError):
            with JobProgress(JOBS, _label, stream=stream).begin(ticker=True) as p:
                p.done(JOBS[0], 0.5)
                raise RuntimeError("a stage failed")
        out = _drain(master, wait=0.5)
    finally:
        stream.close()
        os.close(master)
    text = out.decode().replace("\r\n", "\n")
    assert text.endswith("\n") and text.count("\n") == 1
    assert text.rstrip().split("\r")[-1].startswith("validate: 1/4 jobs")


# ---------------------------------------------------------------------------- run_all
def _fake_job(job):
    """A job of run_all's that does nothing (module level: the pool pickles it by name)."""
    name = job[1]
    if name == "audit":
        return job, ([], [], 0.01), 0.01
    part = ModelRun("toy", "toy.urdf", None, shipped=False)
    if name == "broken":
        part.failures.append({"stage": name, "message": "boom"})
    return job, part, 0.01


def _run_all_fake(monkeypatch, jobs: int, quiet: bool):
    fake = [(0, "static", None, 0.3), (0, "broken", None, 0.3), (0, "rollouts", "x", 1.0)]
    monkeypatch.setattr(runner, "_jobs_for", lambda targets, opts: list(fake))
    monkeypatch.setattr(runner, "_run_job", _fake_job)
    monkeypatch.setattr(runner, "_preload", lambda: None)
    target = (SimpleNamespace(name="toy", urdf_path="toy.urdf"), None, False)
    opts = RunOptions(jobs=jobs, quiet=quiet)
    runs, rows, _ = runner.run_all([target], opts, None, audit=True)
    assert [r.name for r in runs] == ["toy"] and rows == []
    assert [f["message"] for f in runs[0].failures] == ["boom"]


@pytest.mark.parametrize("jobs", [1, 2])
def test_run_all_reports_each_job_from_the_parent(monkeypatch, capfd, jobs):
    _run_all_fake(monkeypatch, jobs, quiet=False)
    out, err = capfd.readouterr()
    assert out == "" and "\r" not in err and "\x1b" not in err
    lines = err.splitlines()
    assert len(lines) == 1 + 4  # the start, then one line per job (the workers print none)
    assert lines[0].startswith(f"validate: 0/4 jobs in {jobs} process")
    assert sorted(re.match(r"validate: (\d)/4 ", x)[1] for x in lines[1:]) == list("1234")
    assert any(" toy: broken FAILED (0.0 s); " in x for x in lines)
    assert any(" seed-formula audit done " in x for x in lines)
    assert lines[-1].startswith("validate: 4/4 ")


@pytest.mark.parametrize("jobs", [1, 2])
def test_run_all_quiet_prints_nothing(monkeypatch, capfd, jobs):
    _run_all_fake(monkeypatch, jobs, quiet=True)
    assert capfd.readouterr() == ("", "")


# ---------------------------------------------------------------------------- the command
def test_validate_on_a_terminal_shows_one_line(tmp_path):
    """A real (cheap) run with stderr on a pseudo-terminal: the line is rewritten in place
    and ends at N/N jobs; the table still goes to stdout."""
    master, slave = _pty()
    cmd = [sys.executable, "-m", "validate.cli", "--model", "pendulum", "--no-audit"]
    proc = subprocess.Popen(
        [*cmd, "--no-report", "--samples", "20", "--duration", "1", "--jobs", "2"],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=slave,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    os.close(slave)
    err = b""
    deadline = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < deadline:
        err += _drain(master, wait=0.2)
    stdout = proc.communicate(timeout=60)[0]
    err += _drain(master, wait=0.2)
    os.close(master)
    assert proc.returncode == 0, err
    text = err.decode()
    assert "\x1b" not in text
    updates = [u.rstrip() for u in text.replace("\r\n", "\n").split("\r") if u.strip()]
    assert len(updates) > 2 and "\n" not in "".join(updates[:-1])
    total = re.match(r"validate: 0/(\d+) jobs", updates[0])[1]
    assert re.fullmatch(rf"validate: {total}/{total} jobs, \d\d:\d\d elapsed\n?", updates[-1])
    assert b"passed" in stdout
