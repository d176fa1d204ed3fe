"""Session fixtures: each model and its Pinocchio reference, computed once; and the browser
tests' headless Chromium (:func:`browser_page`, :func:`viewer_page`)."""

from __future__ import annotations

import contextlib
import dataclasses
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

import bgcrane
from bgcrane.paths import CACHE_ENV
from validate.report.view3d import library

SHIPPED = ("pendulum", "arm", "crane")
#: Samples of the static cross-check, as the core issue asks (at least 1000).
STATIC_SAMPLES = 1000


def pytest_report_header(config):
    """The engines this run tests against, and the wire law the installed MuJoCo applies."""
    from importlib.metadata import version

    from validate.engines.probes import engine_wire_law as probe

    return (
        f"engines: mujoco {version('mujoco')}, pin {version('pin')}; MuJoCo's wire law "
        f"(probed): {probe('crane').law}"
    )


def _session_folder(tmp_path_factory, variable: str, shared_variable: str, name: str):
    """Point ``variable`` at a fresh folder for the session (or the one in
    ``shared_variable``), then restore it."""
    shared = os.environ.get(shared_variable)
    if shared:
        folder = Path(shared)
    elif os.environ.get("PYTEST_XDIST_WORKER"):
        # pytest-xdist's workers share their session's base folder (each has its own below
        # it): one cache for all of them, written whole or not at all (os.replace), so two
        # workers that build the same kernel at once both get a whole one.
        folder = tmp_path_factory.getbasetemp().parent / name
        folder.mkdir(exist_ok=True)
    else:
        folder = tmp_path_factory.mktemp(name)
    before = os.environ.get(variable)
    os.environ[variable] = str(folder)
    yield folder
    if before is None:
        os.environ.pop(variable, None)
    else:
        os.environ[variable] = before


@pytest.fixture(scope="session", autouse=True)
def kernel_cache(tmp_path_factory):
    """A fresh on-disk kernel cache for the session (the CLI's subprocesses inherit it), so the
    suite neither reads nor writes the user's cache and always compiles once from cold; or
    the folder in ``BGCRANE_TEST_KERNEL_CACHE`` (the mutation check shares one between its
    runs: kernels are keyed by their source, so a mutant's changed kernel gets its own)."""
    yield from _session_folder(tmp_path_factory, CACHE_ENV, "BGCRANE_TEST_KERNEL_CACHE", "kernels")


@pytest.fixture(scope="session", autouse=True)
def run_cache(tmp_path_factory):
    """A fresh run cache for the session (the hydraulic lift's run, the report's audit: the
    CLI's subprocesses inherit it), so the suite neither reads nor writes the user's cache, and
    computes each once per session; or ``BGCRANE_TEST_RUN_CACHE``'s (keyed by inputs)."""
    from bgcrane.paths import RUN_CACHE_ENV

    yield from _session_folder(tmp_path_factory, RUN_CACHE_ENV, "BGCRANE_TEST_RUN_CACHE", "runs")


def made_once(tmp_path_factory, name: str, make) -> Path:
    """A folder ``name`` that ``make(folder)`` fills once per test session: under
    pytest-xdist the first worker to ask makes it (the others wait on a lock, then read it),
    so an expensive run serves every test that reads it, whichever worker runs them."""
    from filelock import FileLock

    if not os.environ.get("PYTEST_XDIST_WORKER"):
        folder = tmp_path_factory.mktemp(name)
        make(folder)
        return folder
    root = tmp_path_factory.getbasetemp().parent
    folder, done = root / name, root / f"{name}.done"
    with FileLock(str(root / f"{name}.lock")):
        if not done.exists():
            folder.mkdir(exist_ok=True)
            make(folder)
            done.touch()
    return folder


@pytest.fixture(scope="session")
def full_run(tmp_path_factory):
    """``validate --model all`` with every stage, the audit and the report (``--samples 100``,
    the scenarios' own durations): (exit status, the JSON document, the report folder), for
    every test that reads a whole run's report or results."""
    import json

    from validate.cli import main

    def make(folder: Path) -> None:
        rc = main(["--model", "all", "--out", str(folder / "report"), "--json",
                   str(folder / "all.json"), "--samples", "100", "--quiet"])  # fmt: skip
        (folder / "status").write_text(str(rc))

    folder = made_once(tmp_path_factory, "full_run", make)
    doc = json.loads((folder / "all.json").read_text())
    return int((folder / "status").read_text()), doc, folder / "report"


@pytest.fixture(scope="session")
def crane_fmu(tmp_path_factory) -> Path:
    """The shipped crane exported once, ``validate export-fmu --model crane``: the FMU every
    test of it reads (tests that change it copy it first)."""
    from validate.cli import main

    def make(folder: Path) -> None:
        path = folder / "crane.fmu"
        assert main(["export-fmu", "--model", "crane", "--out", str(path)]) == 0
        path.chmod(0o444)  # read by every test, written by none

    return made_once(tmp_path_factory, "fmu", make) / "crane.fmu"


@pytest.fixture(scope="session")
def engine_wire_law() -> str:
    """The wire law the installed MuJoCo applies to the shipped crane's wire, probed
    (validate.engines.probes): the law a native run compared with MuJoCo must use."""
    from validate.engines.probes import engine_wire_law as probe

    return probe("crane").law


@pytest.fixture(scope="session", params=SHIPPED)
def model_name(request) -> str:
    """Each shipped model's name."""
    return request.param


@pytest.fixture(scope="session")
def native_models() -> dict[str, bgcrane.Model]:
    """The shipped models, loaded once."""
    return {name: bgcrane.load(name) for name in SHIPPED}


@pytest.fixture(scope="session")
def static_results(native_models):
    """The static cross-check of every shipped model against Pinocchio, seed 0."""
    from validate.stages.static_check import run_static_check

    return {
        name: run_static_check(m, samples=STATIC_SAMPLES, seed=0, shipped=True)
        for name, m in native_models.items()
    }


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator, fresh for each test."""
    return np.random.default_rng(12345)


#: Chromium's flags for the browser tests (Chromium from the Debian packages, driven by
#: Playwright): headless, no sandbox, no GPU, no network of its own.
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return found
    return None


@dataclasses.dataclass
class BrowserPage:
    """A page open in headless Chromium, and what it reported while open: ``console_errors``
    (the console's messages of type error), ``page_errors`` (uncaught exceptions) and
    ``failed`` (the URLs of failed requests)."""

    page: object
    console_errors: list[str] = dataclasses.field(default_factory=list)
    page_errors: list[str] = dataclasses.field(default_factory=list)
    failed: list[str] = dataclasses.field(default_factory=list)

    @property
    def errors(self) -> list[str]:
        """The console's errors and the page's exceptions."""
        return [*self.console_errors, *self.page_errors]


def _opener(exe: str):
    """``open_page(path, *, viewport=None, flags=())``: a context manager that launches
    headless Chromium (:data:`CHROMIUM_FLAGS` and ``flags``), opens a new page (of
    ``viewport``, a dict of width and height, or Playwright's default), listens to its console
    errors, page errors and failed requests, loads the file:// page of ``path`` (until its
    ``load`` event) and yields the :class:`BrowserPage`; the browser is closed on leaving."""

    @contextlib.contextmanager
    def open_page(path: Path, *, viewport: dict | None = None, flags=()):
        from playwright.sync_api import sync_playwright

        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=exe, args=[*CHROMIUM_FLAGS, *flags])
            try:
                page = browser.new_page(viewport=viewport) if viewport else browser.new_page()
                opened = BrowserPage(page)
                page.on(
                    "console",
                    lambda m: opened.console_errors.append(m.text) if m.type == "error" else None,
                )
                page.on("pageerror", lambda e: opened.page_errors.append(str(e)))
                page.on("requestfailed", lambda r: opened.failed.append(r.url))
                page.goto(Path(path).resolve().as_uri(), wait_until="load")
                yield opened
            finally:
                browser.close()

    return open_page


@pytest.fixture
def browser_page():
    """Headless Chromium for a page of the report (:func:`_opener`'s ``open_page``). Without
    Chromium on PATH the test is skipped, or fails when ``BGCRANE_REQUIRE_BROWSER=1`` (CI:
    tools/test.sh)."""
    exe = _chromium()
    if exe is None:
        if os.environ.get("BGCRANE_REQUIRE_BROWSER", "") == "1":
            pytest.fail(
                "BGCRANE_REQUIRE_BROWSER=1 but no chromium on PATH (tools/test.sh installs it)"
            )
        pytest.skip("no chromium on PATH; tools/test.sh installs it when it can")
    return _opener(exe)


@pytest.fixture
def viewer_page():
    """:func:`browser_page` for a page with the 3-D viewer: skipped (or failed when
    ``BGCRANE_REQUIRE_BROWSER=1``) without Chromium or without the viewer's bundle
    (tools/build_viewer.sh)."""
    exe = _chromium()
    if exe is None or library() is None:
        if os.environ.get("BGCRANE_REQUIRE_BROWSER", "") == "1":
            pytest.fail("BGCRANE_REQUIRE_BROWSER=1 but no chromium or no viewer bundle")
        pytest.skip("no chromium on PATH, or tools/build_viewer.sh has not run")
    return _opener(exe)
