"""A formula file is something people pass around (issue 37): reading and auditing one is
bounded. Numbers are floats (an overflow is the formula's verdict, not a hang), a text beyond
the documented limits is a one-line error naming the formula (exit 2), and the audit of a
file has a time budget."""

from __future__ import annotations

import json
import signal
import time
from pathlib import Path

import pytest

from validate.audit import main_audit
from validate.audit.formula_audit import audit_formulas
from validate.audit.formula_file import (
    MAX_FORMULA_CHARS,
    MAX_FORMULA_DEPTH,
    MAX_FORMULA_NESTING,
    load_formula_file,
)

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

DATA = Path(__file__).parent / "data"
PENDULUM = DATA / "formulas" / "double_pendulum.toml"
#: Wall-clock bound of one answer [s], as the issue asks; measured 0.3-1.1 s each here (the
#: pendulum's references from Pinocchio and MuJoCo included).
ANSWER_S = 5.0


def _file(tmp_path, formula: str, symbols: str = "") -> Path:
    """The double pendulum's formula file with one formula (TOML lines) and extra symbols."""
    text = PENDULUM.read_text()
    head = text[: text.index("[[formula]]")].replace(
        '"../robots/double_pendulum.urdf"',
        json.dumps(str(DATA / "robots" / "double_pendulum.urdf")),
    )
    path = tmp_path / "hostile.toml"
    path.write_text(
        head.replace("[symbols]\n", "[symbols]\n" + symbols)
        + f'[[formula]]\nname = "hostile"\nquantity = "T"\n{formula}\n'
    )
    return path


@pytest.fixture
def deadline():
    """Fail, rather than hang, a test whose answer takes 20 s (4 x the bound asserted)."""

    def expire(*_):
        raise TimeoutError("no answer within 20 s")

    old = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, 20.0)
    yield
    signal.setitimer(signal.ITIMER_REAL, 0.0)
    signal.signal(signal.SIGALRM, old)


def _audit(tmp_path, capsys, path: Path) -> tuple[int, list[dict] | None, str, float]:
    """The command with its report (LaTeX through SymPy) and JSON: (status, rows, stderr,
    seconds)."""
    js, out = tmp_path / "r.json", tmp_path / "report"
    start = time.perf_counter()
    code = main_audit(
        ["--formulas", str(path), "--samples", "4", "--json", str(js), "--out", str(out)]
    )
    seconds = time.perf_counter() - start
    err = capsys.readouterr().err.strip()
    rows = json.loads(js.read_text()) if js.exists() else None
    return code, rows, err, seconds


OVERFLOWS = [
    ('expr = "9**9**9**9"', "the arithmetic overflows"),
    ('expr = "10**100000000"', "the arithmetic overflows"),
    ('latex = "9^{9^{9^{9}}}"', "the arithmetic overflows"),
    (f'expr = "1{"0" * 400} * m1"', "beyond the floats"),  # an integer literal of 401 digits
    ('expr = "1e999 * m1"', "not finite"),  # Python reads 1e999 as inf
]


@pytest.mark.parametrize(("formula", "says"), OVERFLOWS, ids=[f for f, _ in OVERFLOWS])
def test_an_overflow_is_the_formulas_verdict(tmp_path, capsys, deadline, formula, says):
    """Integer arithmetic without bound (Python's ints) hung the audit: numbers are floats, and
    an overflow or a value that is not finite makes the formula incomplete, saying why."""
    code, rows, err, seconds = _audit(tmp_path, capsys, _file(tmp_path, formula))
    assert seconds < ANSWER_S, seconds
    assert code == 1 and err == "", (code, err)  # a verdict, not an error
    (row,) = rows
    assert row["verdict"] == "incomplete" and row["error"] is None, row
    assert "Overflow: " in row["explanation"] and says in row["explanation"], row


def test_a_symbol_that_overflows_names_itself(tmp_path, capsys, deadline):
    code, rows, _, seconds = _audit(
        tmp_path, capsys, _file(tmp_path, 'expr = "big * m1"', symbols='big = "9**9**9**9"\n')
    )
    assert seconds < ANSWER_S and code == 1
    (row,) = rows
    assert row["verdict"] == "incomplete"
    assert "Uses `big`: its definition overflows" in row["explanation"], row


TOO_BIG = [
    # 200 000 terms: ast.parse raised RecursionError, a traceback and exit 1
    ("terms", 'expr = "' + "+".join(["m1"] * 200_000) + '"', "characters"),
    ("parentheses", 'expr = "' + "(" * 4000 + "m1" + ")" * 4000 + '"', "brackets nested"),
    # under the character limit, deeper than the tree's: a sum of 3000 terms
    ("deep_sum", 'expr = "' + "+".join(["m1"] * 3000) + '"', "nested deeper"),
    ("latex", 'latex = "' + "{" * 200 + "m_1" + "}" * 200 + '"', "brackets nested"),
    ("symbol", 'expr = "s"', "characters"),
]


@pytest.mark.parametrize(("case", "formula", "says"), TOO_BIG, ids=[c for c, _, _ in TOO_BIG])
def test_a_formula_beyond_the_limits_is_one_line_exit_2(
    tmp_path, capsys, deadline, case, formula, says
):
    symbols = f's = "{"+".join(["m1"] * 6000)}"\n' if case == "symbol" else ""
    code, rows, err, seconds = _audit(tmp_path, capsys, _file(tmp_path, formula, symbols))
    assert seconds < ANSWER_S, seconds
    assert code == 2 and rows is None, (code, err)
    assert len(err.splitlines()) == 1 and "hostile.toml" in err and says in err, err
    assert ("symbols.s" if case == "symbol" else "formula 'hostile'") in err, err


def test_the_limits_leave_room_for_real_formulas():
    """The limits are far above what real formulas need: the seed's largest is 569
    characters, brackets 4 deep, its tree 15 deep (measured over the shipped files)."""
    assert MAX_FORMULA_CHARS >= 10 * 569
    assert MAX_FORMULA_NESTING >= 10 * 4 and MAX_FORMULA_DEPTH >= 10 * 15


def test_past_the_time_budget_the_formulas_are_not_evaluated():
    """The audit of a file stops evaluating at its budget: with none, every formula says it
    was not evaluated (incomplete), and nothing is judged."""
    ff = load_formula_file(PENDULUM)
    rows = audit_formulas(ff, samples=2, budget_s=0.0, mujoco=False)
    assert len(rows) == len(ff.formulas) > 5
    for r in rows:
        assert r["verdict"] == "incomplete" and r["error"] is None
        assert r["explanation"].startswith("Not evaluated: the audit of this file ran past")
