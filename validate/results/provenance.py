"""Where a result comes from: versions, git revision, command line, date and seed."""

from __future__ import annotations

import datetime as _dt
import platform
import shlex
import subprocess
import sys
from importlib import metadata
from pathlib import Path

__all__ = ["environment", "git_revision", "provenance"]

_PACKAGES = ("numpy", "scipy", "pin", "mujoco", "yourdfpy", "matplotlib")


def environment() -> dict[str, str]:
    """Versions of Python and of the packages the results depend on (deterministic)."""
    out = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    try:
        out["bgcrane"] = metadata.version("bgcrane")
    except metadata.PackageNotFoundError:
        out["bgcrane"] = "not installed"
    return out


def git_revision() -> str:
    """The project's git revision (with ``-dirty`` for uncommitted changes), or 'unknown'."""
    top = Path(__file__).resolve().parents[2]
    try:
        rev = subprocess.run(
            ["git", "-C", str(top), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(top), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return rev + ("-dirty" if dirty else "")


def provenance(argv: list[str] | None, *, seed: int) -> dict[str, object]:
    """Everything needed to reproduce a run, including what changes from run to run (date)."""
    args = sys.argv[1:] if argv is None else argv
    return {
        "command": shlex.join(["validate", *args]),
        "date_utc": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "git_revision": git_revision(),
        "seed": seed,
        "platform": platform.platform(),
        "versions": environment(),
    }
