"""The text edits the fuzz tests share (tests/test_fuzz_loaders.py, tests/test_fuzz_inputs.py):
each file supplies its own fragments and numbers, the edit is the same."""

from __future__ import annotations

import re

from hypothesis import strategies as st

#: A number as text files write them (the "number" edit replaces one).
NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e-?\d+)?")


def edit_text(draw, text: str, kind: str, i: int, *, nasty, numbers) -> str | None:
    """``text`` with the edit ``kind`` at character ``i``: ``cut`` (a span of up to 200),
    ``insert`` (one of ``nasty``), ``random`` (up to 20 random characters) or ``number`` (a
    number replaced by one drawn from the strategy ``numbers``); None for another kind, which
    the caller makes."""
    if kind == "cut":
        j = draw(st.integers(i, min(len(text), i + 200)))
        return text[:i] + text[j:]
    if kind == "insert":
        return text[:i] + draw(st.sampled_from(nasty)) + text[i:]
    if kind == "random":
        return text[:i] + draw(st.text(max_size=20)) + text[i:]
    if kind == "number":
        found = list(NUMBER.finditer(text))
        if not found:
            return text
        m = found[draw(st.integers(0, len(found) - 1))]
        return text[: m.start()] + draw(numbers) + text[m.end() :]
    return None
