"""Argument types shared by the commands (``validate``, ``validate sweep``): argparse calls
them on the text of an option and reports their ``ArgumentTypeError`` as a usage error.

A module of its own, below both commands, so that the sweep's parser does not import the
CLI that starts it (that was an import circle: cli → runner → stages → sweep → cli); it
imports nothing else, so ``validate --help`` stays as fast.
"""

from __future__ import annotations

import argparse

__all__ = ["positive_float", "positive_int"]


def positive_float(text: str) -> float:
    """A finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def positive_int(text: str) -> int:
    """A whole number ≥ 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected at least 1, got {text!r}")
    return value
