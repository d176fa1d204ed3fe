"""Tests of the seed-formula audit (bgcrane.seed_published, validate.audit)."""

from __future__ import annotations

import ast
import json

import numpy as np
import pytest

from bgcrane.seed_published import (
    FORMULAS,
    SECTIONS,
    Formula,
    evaluate_expression,
    formulas_in_section,
)
from validate import audit

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

#: Smallest error a seeded, deliberate perturbation must show: every perturbation below changes
#: a term of order one of the quantity, so its relative error is far above AGREE_TOL (1e-7).
PERTURBED_MIN_ERROR = 1e-4


@pytest.fixture(scope="module")
def cases():
    """The audit's cases on few samples (4 states per system, seed 1): enough for verdicts."""
    return audit.build_cases(samples=4, seed=1)


@pytest.fixture(scope="module")
def rows():
    """The audit with single-edit corrections only, to keep the file fast."""
    return audit.run_audit(samples=4, seed=1, max_depth=1)


def test_every_section_has_printed_formulas():
    """Each listed section of the seed (2.1, 2.2, 2.3, 3.1, 4, 5, 6) holds encoded formulas."""
    assert set(SECTIONS) == {"2.1", "2.2", "2.3", "3.1", "4", "5", "6"}
    for s in SECTIONS:
        assert formulas_in_section(s), s
    assert {f.section for f in FORMULAS.values()} == set(SECTIONS)


@pytest.mark.parametrize("section", SECTIONS)
def test_audit_covers_every_formula_of_section(rows, section):
    """The audit has a row, with a verdict and the JSON keys, for every formula of a section."""
    ids = {f.id for f in formulas_in_section(section)}
    got = {r["formula_id"] for r in rows if r["section"] == section}
    assert got == ids
    for r in rows:
        if r["section"] == section:
            assert r["verdict"] in ("agrees", "disagrees", "incomplete")
            for key in ("section", "quantity", "verdict", "error", "explanation", "correction"):
                assert key in r


def test_general_formulas_checked_on_every_model(rows):
    """Formulas of 2.1 and 3.1 are checked on the pendulum, the arm and the crane."""
    for fid in ("2.1.lagrange_equation", "3.1.generalised_force"):
        systems = {r["system"] for r in rows if r["formula_id"] == fid}
        assert systems == {"pendulum", "arm", "crane"}


def test_formula_records_are_complete():
    """Every formula carries printed LaTeX, a reading note and evaluable symbols."""
    for f in FORMULAS.values():
        assert f.printed.strip() and f.reading.strip() and f.quantity.strip()
        assert f.kind in ("value", "angle", "residual")


def _perturbed(f: Formula, expr: str) -> Formula:
    return Formula(f.id, f.section, f.quantity, f.printed, expr, f.reading, f.system, f.kind)


@pytest.mark.parametrize(
    ("fid", "system"),
    [
        ("2.3.M12", "arm"),
        ("4.I22", "crane"),
        ("2.2.potential_energy", "pendulum"),
        ("6.L1", "crane"),
    ],
)
def test_perturbing_an_agreeing_formula_makes_it_disagree(cases, fid, system):
    """A formula that agrees turns to ``disagrees`` when a term changes sign or factor."""
    f = FORMULAS[fid]
    case = cases[(fid, system)]
    assert audit.judge(f, case, max_depth=1).verdict == "agrees"
    edits = [
        e
        for e in audit.candidate_edits(f.expr, available=list(case.symbols))
        if e.kind in ("sign", "factor")
    ]
    ref = evaluate_expression(f.expr, case.symbols)
    # The first edit that changes the value (a sign inside an even function does not).
    for e in edits:
        expr = audit.apply_edits(f.expr, [e])
        if np.max(np.abs(evaluate_expression(expr, case.symbols) - ref)) > 1e-6 * np.max(
            np.abs(ref)
        ):
            break
    bad = _perturbed(f, expr)
    out = audit.judge(bad, case, max_depth=1)
    assert out.verdict == "disagrees"
    assert out.error > PERTURBED_MIN_ERROR
    # The search finds its way back to a form that agrees.
    assert out.corrected_expr is not None
    assert audit.judge(_perturbed(f, out.corrected_expr), case).verdict == "agrees"


@pytest.mark.parametrize(
    ("fid", "system"),
    [
        ("2.3.M11", "arm"),
        ("6.tip_jacobian", "crane"),
        ("2.2.dL_dtheta", "pendulum"),
        ("6.gravity_transformer", "crane"),
        ("3.1.generalised_force", "crane"),
    ],
)
def test_applying_the_suggested_correction_makes_it_agree(cases, fid, system):
    """A disagreeing printed formula agrees once its suggested correction is applied."""
    f = FORMULAS[fid]
    case = cases[(fid, system)]
    out = audit.judge(f, case, max_depth=2)
    assert out.verdict == "disagrees"
    assert out.correction and out.corrected_expr
    fixed = audit.judge(_perturbed(f, out.corrected_expr), case)
    assert fixed.verdict == "agrees"


def _synthetic_case(ref, symbols, **kw) -> audit.Case:
    return audit.Case(symbols=symbols, reference=np.asarray(ref), source="the derivation", **kw)


def test_search_finds_a_sign_on_a_derived_formula():
    """On a formula derived by hand, a flipped term is found as the one-edit correction."""
    rng = np.random.default_rng(3)
    x = rng.uniform(-2, 2, 16)
    sym = {"a": 1.5, "b": 0.25, "x": x, "g": 9.81}
    case = _synthetic_case(1.5 * x**2 + 0.25 * np.sin(x), sym)
    hit = audit.search_correction("a*x**2 - b*sin(x)", case, max_depth=1)
    assert hit is not None
    edits, new, err, _ = hit
    assert len(edits) == 1 and edits[0].kind == "sign"
    assert err <= audit.AGREE_TOL
    np.testing.assert_allclose(evaluate_expression(new, sym), case.reference, rtol=1e-12)


def test_search_finds_missing_factor_and_symbol_swap():
    """A missing factor g and an l1/l2 mix-up are each found, and combined in two edits."""
    rng = np.random.default_rng(4)
    c = rng.uniform(-1, 1, 16)
    sym = {"m": 2.0, "g": 9.81, "l1": 1.2, "l2": 0.7, "c2": c}
    case = _synthetic_case(2.0 * 9.81 * 1.2 * c + 2.0 * 0.7, sym)
    hit = audit.search_correction("m*l2*c2 + m*l1", case, max_depth=3)
    assert hit is not None
    kinds = sorted(e.kind for e in hit[0])
    assert len(hit[0]) == 2, hit[0]
    assert "factor" in kinds and "swap" in kinds


def test_undefined_symbol_makes_a_formula_incomplete():
    """A symbol the seed never defines gives ``incomplete``, judged with its candidate."""
    x = np.linspace(0.1, 1.0, 8)
    f = Formula("t.x", "2.1", "q", "y = k x", "k*x", "test", system="all")
    case = _synthetic_case(3.0 * x, {"x": x}, undefined={"k": (3.0, "three")})
    out = audit.judge(f, case)
    assert out.verdict == "incomplete"
    assert "never defined" in out.explanation
    case_no = _synthetic_case(3.0 * x, {"x": x})
    assert audit.judge(f, case_no).verdict == "incomplete"


def test_terms_of_different_sizes_are_incomplete(cases):
    """2.3's printed dynamics (a one-row mass matrix plus a 2x2 term) is ``incomplete``."""
    f = FORMULAS["2.3.equation_of_motion"]
    out = audit.judge(f, cases[(f.id, "arm")], max_depth=1)
    assert out.verdict == "incomplete"
    assert "different sizes" in out.explanation


def test_printed_pendulum_equation_swings_about_the_top():
    """Simulated as printed, 2.2's equation of motion leaves the engines' swing (which agree)."""
    sim = audit.simulate_consequence("2.2.equation_of_motion", "pendulum", duration_s=1.5)
    assert sim is not None
    ref = sim["pinocchio"][:, 0]
    # Pinocchio and MuJoCo RK4 (dt 2e-3) agree to integration error (~1e-9 rad here; 1e-6
    # leaves margin); the printed model, whose gravity pushes away from the bottom, ends far
    # above the engines' amplitude of 1 rad.
    np.testing.assert_allclose(sim["mujoco"][: len(ref), 0], ref, atol=1e-6)
    assert np.max(np.abs(sim["printed"][:, 0])) > 2.0
    assert np.max(np.abs(ref)) <= 1.0 + 1e-6


def test_main_audit_usage_and_json(tmp_path, monkeypatch, capsys):
    """``validate audit`` exits 2 on a usage error and writes the JSON keys of every row."""
    assert audit.main_audit(["--samples", "1"]) == 2
    assert audit.main_audit(["--bogus"]) == 2
    row = {
        "section": "2.2",
        "quantity": "q",
        "formula_id": "2.2.inertia",
        "system": "pendulum",
        "printed": "",
        "verdict": "agrees",
        "error": 0.0,
        "explanation": "x",
        "correction": None,
        "corrected_expr": None,
        "reading": "",
    }
    monkeypatch.setattr(audit, "run_audit", lambda **kw: [row])
    out = tmp_path / "audit.json"
    assert audit.main_audit(["--json", str(out), "--samples", "3"]) == 0
    data = json.loads(out.read_text(encoding="utf-8"))
    assert set(data[0]) >= {"section", "quantity", "verdict", "error", "explanation"}
    assert "2.2.inertia" in capsys.readouterr().out


@pytest.mark.parametrize(
    "fid,system", [("2.3.equation_of_motion", "arm"), ("6.gravity_transformer", "crane")]
)
def test_memoized_evaluation_equals_eval_of_the_edited_source(cases, fid, system):
    """The search evaluates edited trees by reusing the printed subtrees' values; every single
    edit and a spread of pairs must give exactly (bit for bit) what ``eval`` of the compiled
    edited expression gives, errors included."""
    import itertools

    from bgcrane.seed_published import HELPERS

    f = FORMULAS[fid]
    case = cases[(fid, system)]
    matrices = [k for k, v in case.symbols.items() if isinstance(v, np.ndarray) and v.ndim >= 3]
    edits = audit.candidate_edits(
        f.expr,
        available=list(case.symbols),
        extra_terms=case.extra_terms,
        matrix_symbols=matrices,
    )
    prep = audit._Prepared(f.expr)
    names = {**HELPERS, **case.symbols}
    memo: dict = {}
    combos = [[e] for e in edits] + [
        list(c) for c in itertools.islice(itertools.combinations(edits, 2), 0, None, 7)
    ]
    assert len(combos) > 50
    compared = 0
    with np.errstate(all="ignore"):
        for combo in [[], *combos]:
            try:
                code = compile(ast.Expression(prep.edited(combo)), "<edited>", "eval")
                want = eval(code, {"__builtins__": {}}, names)
            except Exception as exc:  # the memoized path must fail the same way
                with pytest.raises(type(exc)):
                    prep.value(combo, names, memo)
                continue
            got = prep.value(combo, names, memo)
            np.testing.assert_array_equal(np.asarray(got, float), np.asarray(want, float))
            compared += 1
    assert compared > 50


@pytest.fixture(scope="module")
def full_audit():
    """The audit as `validate audit` runs it (24 samples, seed 0, search depth 3)."""
    return audit.run_audit()


def test_full_audit_verdict_counts_are_the_readmes(full_audit):
    """The full audit gives the README's counts: of 81 (formula, system) pairs, 57 agree, 15
    disagree and 9 are incomplete (the same with mujoco 4.0 and 4.1: the wire-force reference
    is taken where every MuJoCo wire law is k Δz + c ż)."""
    counts = {v: sum(r["verdict"] == v for r in full_audit) for v in ("agrees", "disagrees")}
    counts["incomplete"] = sum(r["verdict"] == "incomplete" for r in full_audit)
    assert len(full_audit) == 81
    assert counts == {"agrees": 57, "disagrees": 15, "incomplete": 9}


def _row(rows, fid, system):
    hits = [r for r in rows if r["formula_id"] == fid and r["system"] == system]
    assert len(hits) == 1, (fid, system)
    return hits[0]


@pytest.mark.parametrize(
    ("fid", "system", "verdict", "correction"),
    [
        # the pendulum's equation of motion has a sign error (it swings about the upright)
        ("2.2.equation_of_motion", "pendulum", "disagrees", "flip the sign of the term"),
        # the arm's M11 has r1 where r2 belongs
        ("2.3.M11", "arm", "disagrees", "replace one `r1` by `r2`"),
        # the IC-field's e' is defined as dL/dqdot instead of dL/dq
        ("3.1.generalised_force", "pendulum", "disagrees", "replace one `dL_dqdot` by `dL_dq`"),
        ("3.1.generalised_force", "arm", "disagrees", "replace one `dL_dqdot` by `dL_dq`"),
        ("3.1.generalised_force", "crane", "disagrees", "replace one `dL_dqdot` by `dL_dq`"),
        # the gravity terms of sections 4 and 6 miss a g
        ("4.dV_dtheta", "crane", "disagrees", "multiply the term `m3 * r2 * c23` by g"),
        ("6.gravity_transformer", "crane", "disagrees", "multiply the term `m3 * r2 * c23` by g"),
        # the tip Jacobian exchanges l1 and l2
        ("6.tip_jacobian", "crane", "disagrees", "exchange `l1` and `l2` everywhere"),
        # the wire's force law is the engines' (taut)
        ("5.force", "wire", "agrees", ""),
    ],
)
def test_full_audit_findings_the_readme_quotes(full_audit, fid, system, verdict, correction):
    """Each finding the README quotes, with its smallest correction, from the full audit."""
    r = _row(full_audit, fid, system)
    assert r["verdict"] == verdict, r
    assert r["correction"].startswith(correction) if correction else not r["correction"]
    if verdict == "agrees":
        assert r["error"] <= audit.AGREE_TOL
