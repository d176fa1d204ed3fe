"""Tests of the seed-formula audit (bgcrane.io.seed_published, validate.audit)."""

from __future__ import annotations

import ast
import json

import numpy as np
import pytest

from bgcrane.io.seed_published import (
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

    from bgcrane.io.seed_published import HELPERS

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


#: The verdict of every (formula, system) pair of the seed that does not agree, and why, derived
#: by hand from the seed's text (its printed LaTeX, kept in models/formulas/seed_*.toml) and the
#: shipped geometry, not read from the audit's output. Every pair not listed agrees. The verdicts
#: as validate/audit/search.py defines them: 'disagrees', evaluable as printed (every symbol
#: defined, consistent sizes) and of another value; 'incomplete', a symbol the seed never
#: defines, terms of different sizes, or a term left out altogether.
NOT_AGREEING: dict[tuple[str, str], tuple[str, str]] = {
    # 2.2, the pendulum: θ from the downward vertical, V = −½ m g l cos θ (printed, right).
    ("2.2.dL_dtheta", "pendulum"): (
        "disagrees",
        "∂L/∂θ = −∂V/∂θ = −½ m g l sin θ; printed with the + sign",
    ),
    ("2.2.equation_of_motion", "pendulum"): (
        "disagrees",
        "d/dt ∂L/∂θ̇ − ∂L/∂θ = ⅓ m l² θ̈ + ½ m g l sin θ; printed with − (the upright is stable)",
    ),
    # 2.3, the arm: θ1 from the horizontal, θ2 relative to link 1; r1 ≠ r2 (0.5, 0.4 m).
    ("2.3.kinetic_energy", "arm"): (
        "disagrees",
        "link 2 turns at θ̇1 + θ̇2, so its rotational energy is ½ I2 (θ̇1 + θ̇2)², printed ½ I2 θ̇2²",
    ),
    ("2.3.M11", "arm"): (
        "disagrees",
        "M11 = m1 r1² + I1 + m2 (l1² + r2² + 2 l1 r2 c2) + I2: printed r1² inside m2's bracket",
    ),
    ("2.3.ddt_dL_dthetadot", "arm"): (
        "incomplete",
        "d/dt (M θ̇) = M θ̈ + Ṁ θ̇ and M depends on θ2: the Ṁ θ̇ term is left out (and M11 as above)",
    ),
    ("2.3.dL_dtheta", "arm"): (
        "disagrees",
        "∂L/∂θ = (−g(m1 r1 + m2 l1) c1 − m2 g r2 c12, −m2 l1 r2 s2 θ̇1 (θ̇1 + θ̇2) − m2 g r2 c12); "
        "printed, the gravity torques sit in a matrix that multiplies (θ̇1, θ̈2)",
    ),
    ("2.3.equation_of_motion", "arm"): (
        "incomplete",
        "the matrix multiplying θ̈ is printed with one row: a 1-vector added to 2-vectors",
    ),
    # 3.1, the IC-field: ṗ = e′ + E is Lagrange's equation only with e′ = ∂L/∂q.
    **{
        ("3.1.generalised_force", s): ("disagrees", "e′ = ∂L/∂q; printed ∂L/∂q̇ (that is p)")
        for s in ("pendulum", "arm", "crane")
    },
    # 4, the crane.
    ("4.com_velocity", "crane"): ("incomplete", "the Jacobians J_i are announced, never printed"),
    ("4.link_kinetic_energy", "crane"): (
        "incomplete",
        "M_i's 'general form' is announced, never printed",
    ),
    ("4.link_kinetic_energy.jacobian", "crane"): (
        "incomplete",
        "J_i and M_i are never printed (and θ_iᵀ stands where θ̇ᵀ belongs)",
    ),
    ("4.mass_matrix.sum", "crane"): ("incomplete", "J_i and M_i are never printed"),
    ("4.dT_dtheta", "crane"): (
        "disagrees",
        "with ∂I/∂θ the printed C (Christoffel), C θ̇ = İ θ̇ − ∂T/∂θ; ∂T/∂θ is Cᵀ θ̇",
    ),
    ("4.C_matrix", "crane"): (
        "incomplete",
        "it uses C211 (= −C112), which the list of C_ijk never defines",
    ),
    ("4.C_is_dI_dtheta", "crane"): (
        "disagrees",
        "the only matrix ∂I/∂θ gives with θ̇ is İ = C + Cᵀ, not C",
    ),
    ("4.C112", "crane"): ("incomplete", "uses I_1, never defined (C121's same expression has l_1)"),
    ("4.C113", "crane"): ("incomplete", "uses I_1, never defined (C131's same expression has l_1)"),
    ("4.dV_dtheta", "crane"): (
        "disagrees",
        "∂V/∂θ = (0, (m2 r1 + m3 l1) g c2 + m3 g r2 c23, m3 g r2 c23): printed with the opposite "
        "sign, m3 r2 c23 without its g, and times θ̇",
    ),
    # 6, the transformers and the cylinders.
    ("6.gravity_transformer", "crane"): (
        "disagrees",
        "diag(−∂V/∂θ) needs g on m3 r2 c23 too",
    ),
    ("6.theta2", "crane"): (
        "disagrees",
        "arctan(sin θ′/cos θ′) is θ′ only below π/2; the boom triangle's angle θ2′ passes π/2 "
        "within the luff's range (test_printed_cylinder_angles_against_the_mounts)",
    ),
    ("6.theta3", "crane"): (
        "disagrees",
        "the rod mount's arctan(c2.2/b2) enters with +, as c1.2's does for the boom, and θ3′ "
        "passes π/2 too (test_printed_cylinder_angles_against_the_mounts)",
    ),
    ("6.tip_jacobian", "crane"): (
        "disagrees",
        "the tip is at (c1, s1, ·)(l1 c2 + l2 c23) and height l1 s2 + l2 s23; the printed J has "
        "l1 and l2 exchanged (12 m and 10 m)",
    ),
}


def _derived_verdicts() -> dict[tuple[str, str], str]:
    """Every (formula, system) pair of the seed with its derived verdict: the general formulas
    of 2.1 and 3.1 on each of the three models, every other formula on its own system."""
    out = {}
    for f in FORMULAS.values():
        for system in ("pendulum", "arm", "crane") if f.system == "all" else (f.system,):
            out[(f.id, system)] = NOT_AGREEING.get((f.id, system), ("agrees", ""))[0]
    return out


def test_full_audit_verdicts_are_the_derived_ones(full_audit):
    """The full audit's verdict of each (formula, system) pair is the one derived by hand in
    NOT_AGREEING (with its reason), every other pair agreeing; so the counts follow from the
    verdicts (the same with mujoco 4.0 and 4.1: the wire-force reference is taken where every
    MuJoCo wire law is k Δz + c ż)."""
    derived = _derived_verdicts()
    assert set(NOT_AGREEING) <= set(derived)  # no stale entry
    got = {(r["formula_id"], r["system"]): r["verdict"] for r in full_audit}
    assert len(got) == len(full_audit)  # one row per pair
    wrong = {k: (got.get(k), v) for k, v in derived.items() if got.get(k) != v}
    assert not wrong and set(got) == set(derived), wrong
    for r in full_audit:
        if r["verdict"] == "agrees":
            assert r["error"] <= audit.AGREE_TOL


def test_readme_counts_are_the_derived_verdicts():
    """The README's counts (of the pairs, how many agree, disagree, are incomplete) are those
    of the derived verdicts."""
    import collections
    import re
    from pathlib import Path

    readme = Path(__file__).resolve().parent.parent / "README.md"
    text = " ".join(readme.read_text(encoding="utf-8").split())
    hit = re.search(
        r"Of (\d+) \(formula, system\) pairs, (\d+) agree, (\d+) disagree and (\d+) are "
        r"incomplete",
        text,
    )
    assert hit, "the README no longer states the audit's counts"
    counts = collections.Counter(_derived_verdicts().values())
    assert len(counts) == 3 and counts["agrees"] > 0
    assert tuple(map(int, hit.groups())) == (
        sum(counts.values()),
        counts["agrees"],
        counts["disagrees"],
        counts["incomplete"],
    )


def _wrap(a):
    """Angles to (−π, π]."""
    return np.pi - np.mod(np.pi - np.asarray(a), 2 * np.pi)


def test_printed_cylinder_angles_against_the_mounts():
    """6.theta2 and 6.theta3 from the mounts alone (models/crane_equipment.toml and the joint
    origins of models/urdf/crane.urdf, read here; no bgcrane): θ′ is the triangle's angle at
    the hinge between the two mounts. θ = θ′ + arctan(c1.1/a1) + arctan(c1.2/b1) − π/2 and
    θ3 = θ3′ + arctan(c2.1/a2) + arctan(c2.2/b2) + π hold with θ′ itself; the printed
    arctan(sin θ′/cos θ′) is off by π wherever θ′ > π/2, which both joints reach within their
    limits, and the printed − arctan(c2.2/b2) is off by 2 arctan(c2.2/b2) everywhere."""
    import tomllib
    import xml.etree.ElementTree as ET
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent / "models"
    cyl = tomllib.loads((root / "crane_equipment.toml").read_text(encoding="utf-8"))["cylinders"]
    joints = {j.get("name"): j for j in ET.parse(root / "urdf" / "crane.urdf").iter("joint")}

    def xz(p):
        return np.array([p[0], p[2]], dtype=float)

    def triangle(cylinder: str, joint: str):
        c, j = cyl[cylinder], joints[joint]
        hinge = xz([float(v) for v in j.find("origin").get("xyz").split()])
        base, rod = xz(c["base_point_m"]) - hinge, xz(c["rod_point_m"])
        lo, hi = (float(j.find("limit").get(k)) for k in ("lower", "upper"))
        th = np.linspace(lo, hi, 401)  # the joint turns its child about −y: x up toward z
        rod_w = np.stack([rod[0] * np.cos(th) - rod[1] * np.sin(th),
                          rod[0] * np.sin(th) + rod[1] * np.cos(th)], axis=1)  # fmt: skip
        cos_p = rod_w @ base / (np.linalg.norm(base) * np.linalg.norm(rod))
        return th, np.arccos(cos_p), np.abs(base), np.abs(rod)

    th2, p2, (c11, a1), (b1, c12) = triangle("boom_cylinder", "luff")  # column: a vertical
    exact2 = p2 + np.arctan(c11 / a1) + np.arctan(c12 / b1) - np.pi / 2
    printed2 = np.arctan(np.sin(p2) / np.cos(p2)) + np.arctan(c11 / a1) + np.arctan(c12 / b1)
    printed2 -= np.pi / 2
    np.testing.assert_allclose(_wrap(exact2 - th2), 0.0, atol=1e-12)
    obtuse = p2 > np.pi / 2
    assert 0 < obtuse.sum() < len(th2)  # the luff's range crosses π/2
    np.testing.assert_allclose(np.abs(_wrap(printed2 - th2))[obtuse], np.pi, atol=1e-12)
    np.testing.assert_allclose(_wrap(printed2 - th2)[~obtuse], 0.0, atol=1e-12)

    th3, p3, (a2, c21), (b2, c22) = triangle("jib_cylinder", "knuckle")  # boom: a along it
    exact3 = p3 + np.arctan(c21 / a2) + np.arctan(c22 / b2) + np.pi
    printed3 = np.arctan(np.sin(p3) / np.cos(p3)) + np.arctan(c21 / a2) - np.arctan(c22 / b2)
    printed3 += np.pi
    np.testing.assert_allclose(_wrap(exact3 - th3), 0.0, atol=1e-12)
    assert 0 < (p3 > np.pi / 2).sum() < len(th3)
    off = _wrap(printed3 - th3 + 2 * np.arctan(c22 / b2))  # 0 or π: the sign, then the quadrant
    assert np.all(np.isclose(off, 0.0, atol=1e-12) | np.isclose(np.abs(off), np.pi, atol=1e-12))
    assert np.min(np.abs(_wrap(printed3 - th3))) > 2 * np.arctan(c22 / b2) - 1e-12


def test_printed_coriolis_symbols_against_the_printed_inertia():
    """Section 4's C_ijk and what ∂I/∂θ gives, from the printed I(θ) alone (its entries agree
    with the engines; here with arbitrary positive parameters, numpy only): every printed C_ijk
    is the Christoffel symbol ½(∂_k I_ij + ∂_j I_ik − ∂_i I_jk) (C112 and C113 with l_1 for
    their I_1), the printed pattern leaves C211 = −C112 undefined, and the printed C θ̇ is not
    ∂T/∂θ = ½ θ̇ᵀ ∂_i I θ̇ (that is Cᵀ θ̇), nor is C the İ = C + Cᵀ that ∂I/∂θ gives."""
    rng = np.random.default_rng(7)
    iy2, iz2, iy3, iz3, iz1, ix2, ix3 = rng.uniform(1e3, 1e5, 7)
    m2, m3, l1, r1, r2 = *rng.uniform(1e3, 1e4, 2), 12.0, 5.5, 4.5

    def inertia(th):  # the printed I11, I22, I23 = I32, I33; the rest zero
        s2, c2, c3 = np.sin(th[1]), np.cos(th[1]), np.cos(th[2])
        s23, c23 = np.sin(th[1] + th[2]), np.cos(th[1] + th[2])
        i11 = (iy2 * s2**2 + iy3 * s23**2 + iz1 + iz2 * c2**2 + iz3 * c23**2
               + m2 * r1**2 * c2**2 + m3 * (l1 * c2 + r2 * c23) ** 2)  # fmt: skip
        i22 = ix2 + ix3 + m3 * l1**2 + m2 * r1**2 + m3 * r2**2 + 2 * m3 * l1 * r2 * c3
        i23 = ix3 + m3 * r2**2 + m3 * l1 * r2 * c3
        return np.array([[i11, 0, 0], [0, i22, i23], [0, i23, ix3 + m3 * r2**2]])

    th, td = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
    h = 1e-6
    d = np.array([(inertia(th + h * e) - inertia(th - h * e)) / (2 * h) for e in np.eye(3)])
    c = 0.5 * (np.einsum("kij->ijk", d) + np.einsum("jik->ijk", d) - np.einsum("ijk->ijk", d))
    s2, c2, s3 = np.sin(th[1]), np.cos(th[1]), np.sin(th[2])
    s23, c23 = np.sin(th[1] + th[2]), np.cos(th[1] + th[2])
    printed = {  # (i, j, k) -> the printed C_ijk, I_1 read as l_1
        (0, 0, 1): (iy2 - iz2 - m2 * r1**2) * c2 * s2
        + (iy3 - iz3) * c23 * s23
        - m3 * (l1 * c2 + r2 * c23) * (l1 * s2 + r2 * s23),
        (0, 0, 2): (iy3 - iz3) * c23 * s23 - m3 * r2 * s23 * (l1 * c2 + r2 * c23),
        (0, 1, 0): (iy2 - iz2 - m2 * r1**2) * c2 * s2
        + (iy3 - iz3) * c23 * s23
        - m3 * (l1 * c2 + r2 * c23) * (l1 * s2 + r2 * s23),
        (0, 2, 0): (iy3 - iz3) * c23 * s23 - m3 * r2 * s23 * (l1 * c2 + r2 * c23),
        (1, 1, 2): -m3 * l1 * r2 * s3,
        (1, 2, 1): -m3 * l1 * r2 * s3,
        (1, 2, 2): -m3 * l1 * r2 * s3,
        (2, 0, 0): (iz3 - iy3) * c23 * s23 + m3 * r2 * s23 * (l1 * c2 + r2 * c23),
        (2, 1, 1): m3 * l1 * r2 * s3,
    }
    scale = np.max(np.abs(c))
    for (i, j, k), value in printed.items():
        assert abs(value - c[i, j, k]) < 1e-8 * scale, (i + 1, j + 1, k + 1)
    # every other symbol vanishes, but c_211, which the printed matrix uses undefined
    rest = [(i, j, k) for i in range(3) for j in range(3) for k in range(3)]
    rest = [x for x in rest if x not in printed and x != (1, 0, 0)]
    assert max(abs(c[x]) for x in rest) < 1e-8 * scale
    assert abs(c[1, 0, 0] + c[0, 0, 1]) < 1e-8 * scale and abs(c[1, 0, 0]) > 1e-3 * scale
    cm = c @ td  # C(θ, θ̇)
    dt_dth = 0.5 * np.einsum("j,ijk,k->i", td, d, td)  # ∂T/∂θ
    idot = np.einsum("kij,k->ij", d, td)
    np.testing.assert_allclose(cm.T @ td, dt_dth, atol=1e-8 * np.max(np.abs(dt_dth)))
    assert np.max(np.abs(cm @ td - dt_dth)) > 0.1 * np.max(np.abs(dt_dth))
    np.testing.assert_allclose(cm + cm.T, idot, atol=1e-8 * np.max(np.abs(idot)))
    assert np.max(np.abs(cm - idot)) > 0.1 * np.max(np.abs(idot))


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
