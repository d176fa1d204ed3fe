"""Write a report folder or a file whole or not at all, never over an earlier one unasked."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

from bgcrane.errors import ReportError

__all__ = ["write_dir_atomically", "write_file_atomically"]


def _refuse_existing(path: Path, force: bool) -> None:
    if not path.exists():
        return
    if path.is_dir() and not any(path.iterdir()):
        return  # an empty folder holds nothing to lose
    if not force:
        raise ReportError(
            f"{path}: already exists; choose another --out/--json, or pass --force to replace it"
        )


def write_dir_atomically(
    out: str | os.PathLike, fill: Callable[[Path], None], *, force: bool = False
) -> Path:
    """Build a folder in a temporary sibling, then rename it into place.

    A run that fails midway (an exception in ``fill``) leaves no half-written folder: the
    temporary one is removed and an earlier folder at ``out`` is untouched.

    Args:
        out: the destination folder.
        fill: writes the folder's files into the path it is given.
        force: replace an existing non-empty destination.

    Returns:
        The destination.

    Raises:
        ReportError: the destination exists (and not ``force``) or cannot be written.
    """
    out = Path(out)
    _refuse_existing(out, force)
    parent = out.parent if str(out.parent) else Path(".")
    try:
        parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=parent))
    except OSError as exc:
        raise ReportError(f"{out}: cannot create the report folder: {exc.strerror}") from None
    try:
        fill(tmp)
        os.chmod(tmp, 0o755)
        if out.exists():
            if out.is_dir() and not any(out.iterdir()):
                out.rmdir()
            else:
                old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=parent))
                old.rmdir()
                os.rename(out, old)
                os.rename(tmp, out)
                shutil.rmtree(old, ignore_errors=True)
                return out
        os.rename(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def write_file_atomically(
    path: str | os.PathLike, data: bytes | str, *, force: bool = False
) -> Path:
    """Write a file through a temporary sibling and ``os.replace``.

    Args:
        path: the destination file.
        data: its content (str is written as UTF-8).
        force: replace an existing file.

    Returns:
        The destination.

    Raises:
        ReportError: the file exists (and not ``force``) or cannot be written.
    """
    path = Path(path)
    _refuse_existing(path, force)
    if isinstance(data, str):
        data = data.encode("utf-8")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.partial-", dir=path.parent)
    except OSError as exc:
        raise ReportError(f"{path}: cannot write: {exc.strerror}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path
