"""Reading a TOML file someone wrote: one place for the errors every reader gives."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

from bgcrane.errors import ModelFileError

__all__ = ["finite_number", "read_toml"]


def finite_number(raw: object) -> bool:
    """Whether a TOML value is a number (an int or a float, not a bool) that is a finite
    float: NaN, ±inf and integers beyond the float range (``1`` and 400 zeros) are not."""
    if isinstance(raw, bool) or not isinstance(raw, int | float):
        return False
    try:
        return math.isfinite(raw)
    except OverflowError:  # an int too large for a float
        return False


def read_toml(path: str | Path, what: str) -> dict:
    """The parsed TOML file.

    Args:
        path: the file.
        what: what it is, for messages (``'formula file'``, ``'map file'``...).

    Raises:
        ModelFileError: ``"<what> not found"``, not readable, not UTF-8, or not valid TOML
            (with the parser's line and column; also arrays or tables nested too deep for the
            parser's recursion, an integer of more digits than Python converts).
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
    except RecursionError:
        raise ModelFileError(path, "not valid TOML: arrays or tables nested too deep") from None
    except ValueError as exc:  # TOMLDecodeError, or an integer beyond int's digit limit
        raise ModelFileError(path, f"not valid TOML: {exc}") from None
