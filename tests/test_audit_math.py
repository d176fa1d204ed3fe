"""The seed audit's section draws its formulas as mathematics (issue 41): every printed formula
rendered, corrections with the changed term boxed where the edit is, rows grouped by the seed's
sections with the findings first."""

from __future__ import annotations

import re

import pytest

from bgcrane.io.seed_published import FORMULAS, SECTION_TITLES, SECTIONS
from validate.audit.edits import candidate_edits
from validate.audit.latex import to_latex
from validate.audit.mathsvg import MARK_EDGE, _Piece, plain_tex, render_math
from validate.audit.rewrite import _Prepared
from validate.audit.section import VERDICT_ORDER, audit_math, audit_section, seed_symbol_tex
from validate.report.html import Heading, Image, Table

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)


def _boxes(tex: str):
    from matplotlib.font_manager import FontProperties
    from matplotlib.mathtext import MathTextParser

    return _Piece(tex, MathTextParser("path"), FontProperties(size=12))


def test_every_printed_formula_of_the_seed_is_drawn(tmp_path):
    for f in FORMULAS.values():
        path = tmp_path / "f.svg"
        assert render_math(f.printed, path), f.id
        text = path.read_text()
        assert text.lstrip().startswith("<?xml") and "<path" in text, f.id


def test_a_planted_wrong_sign_is_boxed_at_its_term():
    expr = "a*x + b*y + c*z"
    edits = candidate_edits(expr, available=["a", "b", "c", "x", "y", "z"])
    flip = next(e for e in edits if e.text == "flip the sign of the term `b * y`")
    marked = _Prepared(expr).marked_source([flip])
    assert marked.count("MARK(") == 1 and "MARK(-(b * y))" in marked
    tex = to_latex(marked)
    assert tex.count(r"\MARK{") == 1 and re.search(r"- \\MARK\{b y\}", tex), tex
    # the box lies where "b y" is drawn: after what SymPy writes before it, as wide as "b y"
    whole = _boxes(tex)
    ((x0, y0, x1, y1),) = whole.boxes
    left = _boxes(tex[: tex.index(r"\MARK")]).width
    assert abs(x0 - left) < 8 and abs((x1 - x0) - _boxes("b y").width) < 4 and y0 < 0 < y1
    assert plain_tex(tex) == tex.replace(r"\MARK", "")


def test_a_swapped_symbol_marks_only_that_symbol():
    expr = "m1*r1**2 + m2*(l1**2 + r1**2)"
    edits = candidate_edits(expr, available=["m1", "m2", "r1", "r2", "l1"])
    subst = [e for e in edits if e.kind == "subst" and e.arg == "r2"]
    marked = _Prepared(expr).marked_source([subst[1]])  # the second r1 (inside m2's bracket)
    assert marked == "m1 * r1 ** 2 + m2 * (l1 ** 2 + MARK(r2) ** 2)"
    tex = to_latex(marked, {"r2": "r_2"})
    assert r"\MARK{r_2}^{2}" in tex


def test_a_dropped_term_leaves_no_mark_an_added_term_is_marked():
    expr = "a*x + b*y"
    edits = candidate_edits(expr, available=["a", "b", "x", "y"], extra_terms={"w": "w"})
    drop = next(e for e in edits if e.kind == "drop")
    add = next(e for e in edits if e.kind == "add")
    assert "MARK" not in _Prepared(expr).marked_source([drop])
    assert _Prepared(expr).marked_source([add]).endswith("+ MARK(w)")


@pytest.mark.parametrize(("name", "tex"), [("th", r"\theta"), ("td2", r"\dot{\theta}_{2}"),
                                           ("tdd1", r"\ddot{\theta}_{1}"), ("th2p", r"\theta'_{2}"),
                                           ("m_i", "m_{i}"), ("Ix2", "I_{x2}"),
                                           ("c1_2", "c_{1,2}"), ("l", "l")])  # fmt: skip
def test_seed_symbols_are_written_as_the_seed_writes_them(name, tex):
    assert seed_symbol_tex(name) == tex


def _rows():
    """Rows as the audit gives them, without running it: a disagreement and an agreement in
    one section, an incomplete one in another, planted."""
    ids = [*[i for i in FORMULAS if FORMULAS[i].section == "2.2"][:3], "2.3.M11"]
    verdicts = ["agrees", "disagrees", "agrees", "incomplete"]
    out = []
    for fid, v in zip(ids, verdicts, strict=True):
        f = FORMULAS[fid]
        marked = None if v == "agrees" else f"MARK(-({f.expr}))"
        out.append({"section": f.section, "quantity": f.quantity, "formula_id": fid,
                    "system": "pendulum", "verdict": v, "error": None if v == "agrees" else 1.0,
                    "explanation": "x", "correction": None if v == "agrees" else "flip",
                    "marked_expr": marked})  # fmt: skip
    return out


def test_the_section_groups_by_seed_section_findings_first(tmp_path):
    rows = _rows()
    paths = audit_math(rows, tmp_path / "audit", {})
    section = audit_section(rows, paths)
    headings = [b for b in section.blocks if isinstance(b, Heading)]
    tables = [b for b in section.blocks if isinstance(b, Table)]
    expect = sorted({r["section"] for r in rows}, key=SECTIONS.index)
    assert [h.text for h in headings] == [f"{s} {SECTION_TITLES[s]}" for s in expect]
    for sec, table in zip(expect, tables, strict=True):
        mine = [r for r in rows if r["section"] == sec]
        verdicts = [row[1] for row in table.rows]
        assert verdicts == sorted(verdicts, key=VERDICT_ORDER.__getitem__)
        assert sorted(verdicts) == sorted(r["verdict"] for r in mine)
        for row in table.rows:
            images = [c for c in row[3] if isinstance(c, Image)]
            assert images and (tmp_path / images[0].filename).is_file()  # printed, always
            assert len(images) == (1 if row[1] == "agrees" else 2)  # + corrected
            if len(images) == 2:  # the corrected one has its box (the mark's edge colour)
                assert MARK_EDGE in (tmp_path / images[1].filename).read_text()
                assert MARK_EDGE not in (tmp_path / images[0].filename).read_text()


def test_every_row_of_the_seed_audit_has_its_printed_formula_drawn(tmp_path):
    """The 81 rows of the real audit (8 samples, as the report): each printed formula drawn,
    each correction the search found drawn with at least one box."""
    import json

    from validate.audit.section import AUDIT_SAMPLES
    from validate.audit.seed import run_audit

    rows = run_audit(samples=AUDIT_SAMPLES, seed=0)
    assert len(rows) == 81
    audit_math(rows, tmp_path, {})
    math = json.loads((tmp_path / "math.json").read_text())
    assert all(m["printed_svg"] and (tmp_path / m["printed_svg"]).stat().st_size > 0 for m in math)
    fixed = [(r, m) for r, m in zip(rows, math, strict=True) if r["marked_expr"]]
    assert fixed and all(m["corrected_svg"] for _, m in fixed)
    assert all("MARK(" in r["marked_expr"] for r, _ in fixed if "drop" not in r["correction"])
