"""Reading a TOML file someone wrote: one place for the errors every reader gives."""

from __future__ import annotations

import tomllib
from pathlib import Path

from .errors import ModelFileError

__all__ = ["read_toml"]


def read_toml(path: str | Path, what: str) -> dict:
    """The parsed TOML file.

    Args:
        path: the file.
        what: what it is, for messages (``'formula file'``, ``'map file'``...).

    Raises:
        ModelFileError: ``"<what> not found"``, not readable, not UTF-8, or not valid TOML
            (with the parser's line and column).
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ModelFileError(path, f"{what} not found") from None
    except IsADirectoryError:
        raise ModelFileError(path, f"{what} not found (a folder)") from None
    except OSError as exc:
        raise ModelFileError(path, f"cannot read the {what}: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise ModelFileError(path, f"not valid TOML: not UTF-8 ({exc.reason})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(path, f"not valid TOML: {exc}") from None
