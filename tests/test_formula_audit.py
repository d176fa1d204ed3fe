"""validate audit --formulas: hand-derived formulas on robot files no one here wrote, judged
against Pinocchio (and the native model and MuJoCo), with planted mistakes found and corrected,
dimensional errors flagged, bad files named (issue 18)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from validate.audit import AGREE_TOL, main_audit
from validate.audit.formula_audit import audit_formulas
from validate.audit.formula_file import load_formula_file
from validate.audit.formula_units import dimension_of
from validate.audit.latex import LatexError, parse_latex, to_latex

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

DATA = Path(__file__).parent / "data"
PENDULUM = DATA / "formulas" / "double_pendulum.toml"


@pytest.fixture(scope="module")
def correct_rows():
    return audit_formulas(load_formula_file(PENDULUM), samples=16, seed=3)


def test_correct_formulas_agree_with_every_engine(correct_rows):
    """The double pendulum of example-robot-data, derived by hand (M, C, C q̇, g, τ, T, V, the
    tip and a Jacobian entry; Python and LaTeX): every formula agrees with Pinocchio, the
    native model and (where it gives the quantity) MuJoCo's import of the URDF."""
    assert [r["verdict"] for r in correct_rows] == ["agrees"] * len(correct_rows)
    for r in correct_rows:
        assert r["units"] is None, r
        assert set(r["references"]) >= {"pinocchio", "native"}
        assert max(r["references"].values()) < 1e-13, r  # round-off, far below AGREE_TOL
    with_mujoco = {r["quantity"] for r in correct_rows if "mujoco" in r["references"]}
    assert {"M[1,1]", "g[2]", "Cqd[1]", "tau[2]"} <= with_mujoco


def _file(tmp_path, formulas: str, symbols: str = "") -> Path:
    text = PENDULUM.read_text()
    head = text[: text.index("[[formula]]")]
    head = head.replace(
        '"../robots/double_pendulum.urdf"',
        json.dumps(str(DATA / "robots" / "double_pendulum.urdf")),
    )
    path = tmp_path / "f.toml"
    path.write_text(head.replace("[symbols]\n", "[symbols]\n" + symbols) + formulas)
    return path


PLANTED = [
    # (formula, expected verdict, a phrase of the correction, a phrase of the corrected formula)
    ('quantity = "g[2]"\nexpr = "-m2*g*(y2*c12 - z2*s12)"', "disagrees", "flip the sign", "m2 * g"),
    (
        'quantity = "M[2,2]"\nexpr = "I2 + m1*(y2**2 + z2**2)"',
        "disagrees",
        "`m1` by `m2`",
        "m2 * (y2",
    ),
    (
        'quantity = "M[1,1]"\nexpr = "I1 + m1*(y1**2 + z1**2) + I2 '
        '+ m2*(l1**2 + y2**2 + z2**2) + beta"',
        "disagrees",
        "by 2",
        "beta * 2",
    ),
    (
        'quantity = "g[2]"\nexpr = "m2*g*(y2*cos(theta1 + theta2) - z2*cos(theta1 + theta2))"',
        "disagrees",
        "`cos` by `sin`",
        "sin(theta1 + theta2)",
    ),
    (
        'quantity = "M[2,2]"\nlatex = "m_2 (y_2^2 + z_2^2)"',
        "incomplete",
        "rotation share of link 'link2'",
        r"\mathrm{link2\_rotation}",
    ),
    (
        'quantity = "M[1,2]"\nexpr = "I2 + m2*(y2**2 + z2**2) + beta + I1"',
        "disagrees",
        "drop the term `I1`",
        "beta",
    ),
    (
        'quantity = "g[1]"\nlatex = "m_1 g (y_1 \\\\cos\\\\theta_2 - z_1 \\\\sin\\\\theta_2) '
        "+ m_2 g (-l_1 \\\\sin\\\\theta_1 "
        '+ y_2 \\\\cos(\\\\theta_1 + \\\\theta_2) - z_2 \\\\sin(\\\\theta_1 + \\\\theta_2))"',
        "disagrees",
        "`theta2` by `theta1`",
        r"\cos{\left(\theta_{1} \right)}",
    ),
]


@pytest.mark.parametrize(
    "body, verdict, fix, corrected",
    PLANTED,
    ids=[
        "sign",
        "swapped_mass",
        "factor_2",
        "sin_cos",
        "missing_term",
        "extra_term",
        "swapped_angle",
    ],
)
def test_each_planted_mistake_is_found_and_corrected(tmp_path, body, verdict, fix, corrected):
    (row,) = audit_formulas(
        load_formula_file(_file(tmp_path, f'[[formula]]\nname = "x"\n{body}\n')), samples=12
    )
    assert row["verdict"] == verdict, row
    assert row["error"] > 1e3 * AGREE_TOL
    assert fix in row["correction"], row["correction"]
    assert corrected in row["corrected"], row["corrected"]
    if "latex" in body:  # LaTeX in, LaTeX out
        assert "\\" in row["corrected"] and "**" not in row["corrected"]


def test_a_dimensionally_wrong_formula_is_flagged_even_when_the_numbers_agree(tmp_path):
    """y2 is 1.9e-10 m, so I2 + m2 (y2 + z2²) agrees numerically to 4e-9: only the units show
    that a length was added to an area."""
    path = _file(
        tmp_path,
        '[[formula]]\nname = "u"\nquantity = "M[2,2]"\nexpr = "I2 + m2*(y2 + z2**2)"\n'
        '[[formula]]\nname = "w"\nquantity = "g[2]"\nexpr = "m2*(y2*c12 - z2*s12)"\n',
    )
    rows = audit_formulas(load_formula_file(path), samples=8)
    assert rows[0]["verdict"] == "disagrees"
    assert "`y2` is in m but `z2 ** 2` in m^2" in rows[0]["units"]
    assert rows[0]["error"] < AGREE_TOL  # the numbers alone would have let it through
    # A whole formula in the wrong unit (a torque without g): kg m against kg m^2 s^-2.
    assert rows[1]["units"] == "the formula is in kg m, g[2] in kg m^2 s^-2"


def test_unit_algebra():
    units = {"m": (1, 0, 0), "l": (0, 1, 0), "th": (0, 0, 0), "w": (0, 0, -1), "k": None}
    assert dimension_of("m*l**2*w**2*sin(th)", units) == (1, 2, -2)
    assert dimension_of("m*l + k", units) == (1, 1, 0)  # an unknown unit takes any
    assert dimension_of("sqrt(l**2)", units) == (0, 1, 0)
    with pytest.raises(ValueError, match="sin"):
        dimension_of("sin(l)", units)


def test_undefined_and_unknown_names_are_incomplete_with_the_name(tmp_path):
    path = _file(
        tmp_path,
        '[[formula]]\nname = "a"\nquantity = "M[2,2]"\nexpr = "I2 + m3*z2**2"\n'
        '[[formula]]\nname = "b"\nquantity = "g[1]"\nexpr = "m9*g"\n'
        '[[formula]]\nname = "c"\nquantity = "Q[1]"\nexpr = "m1"\n'
        '[[formula]]\nname = "d"\nquantity = "M[3,1]"\nexpr = "m1"\n'
        '[[formula]]\nname = "e"\nquantity = "T"\nlatex = "\\\\frac{1}{2} m_1 \\\\unknown"\n'
        '[[formula]]\nname = "f"\nquantity = "T"\nexpr = "m1 +* 2"\n'
        '[[formula]]\nname = "h"\nquantity = "T"\nexpr = "__import__(1)"\n',
        symbols='m9 = "link9.mass"\nm8 = "link1.volume"\n',
    )
    rows = {r["name"]: r for r in audit_formulas(load_formula_file(path), samples=4)}
    assert all(r["verdict"] == "incomplete" for r in rows.values())
    assert "`m3`, which the file does not define" in rows["a"]["explanation"]
    assert "'link9' is neither a link nor a joint" in rows["b"]["explanation"]
    assert "unknown quantity 'Q[1]'" in rows["c"]["explanation"]
    assert "1-based" in rows["d"]["explanation"]
    assert "unknown command '\\unknown'" in rows["e"]["explanation"]
    assert "cannot be read" in rows["f"]["explanation"]
    assert "unknown function '__import__'" in rows["h"]["explanation"]


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("model = 3\n", "'model'"),
        ('model = "nowhere.urdf"\n[coordinates]\nq=["a"]\nqd=["b"]\n', "does not exist"),
        ('model = "pendulum"\nmodl = 1\n', "modl"),
        ('model = "pendulum"\n[coordinates]\nq = ["a", "b"]\nqd = ["c"]\n', "coordinates.q"),
        ('model = "pendulum"\n[coordinates]\nq = ["a"]\nqd = ["b"]\n', "no [[formula]]"),
        (
            'model = "pendulum"\n[coordinates]\nq = ["a"]\nqd = ["b"]\n[[formula]]\nname = "x"\n'
            'quantity = "T"\n',
            "formula 'x'",
        ),
        (
            'model = "pendulum"\n[coordinates]\nq = ["a"]\nqd = ["b"]\n[symbols]\nsin = 1\n'
            '[[formula]]\nname = "x"\nquantity = "T"\nexpr = "1"\n',
            "symbols.sin",
        ),
        ("model = [\n", "not valid TOML"),
    ],
    ids=[
        "model_type",
        "no_robot",
        "unknown_key",
        "coordinate_count",
        "no_formula",
        "no_expr",
        "symbol_name",
        "not_toml",
    ],
)
def test_bad_files_are_a_named_one_line_error_exit_2(tmp_path, capsys, text, fragment):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main_audit(["--formulas", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "bad.toml" in err and fragment in err, err


def test_the_command_exit_codes_json_and_report(tmp_path, capsys):
    js, out = tmp_path / "r.json", tmp_path / "rep"
    assert (
        main_audit(
            ["--formulas", str(PENDULUM), "--samples", "6", "--json", str(js), "--out", str(out)]
        )
        == 0
    )
    rows = json.loads(js.read_text())
    assert {r["name"] for r in rows} >= {"M11", "g1", "T", "tip_z"}
    page = (out / "index.html").read_text()
    svgs = sorted(out.glob("*.svg"))
    assert len(svgs) >= len(rows) and all(s.read_text().lstrip().startswith("<?xml") for s in svgs)
    assert "http://" not in page.replace("http://www.w3.org", "") and "<script" not in page
    assert (out / "consequence.png").is_file() and "What your equations of motion do" in page
    bad = _file(
        tmp_path, '[[formula]]\nname = "x"\nquantity = "g[2]"\nexpr = "-m2*g*(y2*c12 - z2*s12)"\n'
    )
    assert main_audit(["--formulas", str(bad), "--samples", "6"]) == 1
    assert "flip the sign" in capsys.readouterr().out


def test_latex_reader_names_symbols_as_the_issue_says():
    p = parse_latex(
        r"\frac{1}{2} m_1 \dot{\theta}_1^2 + I_{y2} \ddot{\theta}_2 s_{12} \cos\theta_1"
    )
    assert {"m1", "dtheta1", "Iy2", "ddtheta2", "s12", "theta1"} <= set(p.names)
    assert p.names["dtheta1"] == r"\dot{\theta}_{1}"
    back = to_latex("2*m1*dtheta1", p.names)
    assert back == r"2 \dot{\theta}_{1} m_{1}"
    with pytest.raises(LatexError, match="character"):
        parse_latex(r"m_1 + \frac{1}")


def test_a_ur_arm_formula_file(tmp_path):
    """UR5 (example-robot-data), through the world link it roots at: the base joint turns
    about the world's z axis, so it never moves the tool along z and turns it about z."""
    ur5 = DATA / "robots" / "ur5_robot.urdf"
    path = tmp_path / "ur5.toml"
    path.write_text(
        f"model = {json.dumps(str(ur5))}\ntip_frame = 'tool0'\n[coordinates]\n"
        "q = ['q1', 'q2', 'q3', 'q4', 'q5', 'q6']\nqd = ['w1', 'w2', 'w3', 'w4', 'w5', 'w6']\n"
        "[[formula]]\nname = 'J31'\nquantity = 'J[3,1]'\nexpr = '0'\n"
        "[[formula]]\nname = 'J61'\nquantity = 'J[6,1]'\nexpr = '1'\n"
        "[[formula]]\nname = 'g1'\nquantity = 'g[1]'\nexpr = '0'\n"
        "[[formula]]\nname = 'g1_wrong'\nquantity = 'g[1]'\nexpr = 'g[2]'\n"
    )
    rows = {r["name"]: r for r in audit_formulas(load_formula_file(path), samples=8)}
    # The base joint turns about the world's z axis: it never moves the tool along z, and
    # gravity (along -z) has no torque about it whatever the arm's pose.
    assert rows["J31"]["verdict"] == "agrees" and rows["J61"]["verdict"] == "agrees"
    assert rows["g1"]["verdict"] == "agrees"
    assert rows["g1_wrong"]["verdict"] == "incomplete"  # g[2] is not a formula: named
    assert "not a formula" in rows["g1_wrong"]["explanation"]


@pytest.mark.parametrize("name", ["seed_pendulum", "seed_arm"])
def test_a_seed_file_through_formulas_gives_the_seed_audits_verdicts(tmp_path, name):
    """The seed's formulas live in models/formulas/ in this format (audit = "seed"): through
    --formulas they get exactly the seed audit's verdicts, and exit 1 (the seed has errors)."""
    import bgcrane
    from validate.audit import run_audit
    from validate.audit.formula_file import seed_file_ids

    path = Path(bgcrane.__file__).parent.parent / "models" / "formulas" / f"{name}.toml"
    ids = seed_file_ids(path)
    js = tmp_path / "seed.json"
    assert main_audit(["--formulas", str(path), "--samples", "8", "--json", str(js)]) == 1
    got = {(r["formula_id"], r["system"]): r["verdict"] for r in json.loads(js.read_text())}
    want = {(r["formula_id"], r["system"]): r["verdict"] for r in run_audit(samples=8, only=ids)}
    assert got == want and len(got) >= len(ids)
    assert "disagrees" in got.values()


def test_the_equations_of_motion_of_a_file_are_run_beside_pinocchio(tmp_path):
    """A file with every entry of M, C q̇ and g is an equation of motion: run from rest, the
    correct one follows Pinocchio's aba to round-off (amplified by the upright double
    pendulum's instability: 1.1e-13 rad measured at 1 s), one sign error in g2 leaves it
    within a tenth of a second."""
    import numpy as np

    from validate.audit.formula_motion import simulate_eom

    good = simulate_eom(load_formula_file(PENDULUM))
    first = 501  # 1 s at 2 ms
    assert np.abs(good["formulas"][:first] - good["pinocchio"][:first]).max() < 1e-10
    text = PENDULUM.read_text().replace(
        'expr = "m2*g*(y2*c12 - z2*s12)"', 'expr = "-m2*g*(y2*c12 - z2*s12)"'
    )
    text = text.replace(
        '"../robots/double_pendulum.urdf"',
        json.dumps(str(DATA / "robots" / "double_pendulum.urdf")),
    )
    bad_path = tmp_path / "bad.toml"
    bad_path.write_text(text)
    bad = simulate_eom(load_formula_file(bad_path))
    assert np.abs(bad["formulas"][:50] - bad["pinocchio"][:50]).max() > 0.1
    # Without g there is no equation of motion to run.
    partial = tmp_path / "partial.toml"
    partial.write_text(text.split('[[formula]]\nname = "g1"')[0])
    assert simulate_eom(load_formula_file(partial)) is None


def test_a_symbol_expression_cannot_escape_into_python(tmp_path):
    """A [symbols] expression is evaluated only if it is arithmetic: attribute chains (the
    classic way out of an eval without builtins) are refused, naming the symbol."""
    escape = "().__class__.__bases__[0].__subclasses__()"
    path = _file(
        tmp_path,
        '[[formula]]\nname = "x"\nquantity = "T"\nexpr = "evil"\n',
        symbols=f"evil = {json.dumps(escape)}\n",
    )
    (row,) = audit_formulas(load_formula_file(path), samples=2)
    assert row["verdict"] == "incomplete"
    assert "Uses `evil`: not a formula" in row["explanation"]
