"""The audit of a formula file: every formula evaluated at seeded random states and judged
against Pinocchio (the verdict), the native model and MuJoCo's import of the URDF, with the
correction search (:func:`validate.audit.judge`) given the file's own exchangeable symbols and
the model's own missing terms (each link's share of M, T, V, g and τ)."""

from __future__ import annotations

import ast
import itertools
import math
import re
import tempfile
import time
from pathlib import Path

import numpy as np

from bgcrane.errors import BgcraneError, ModelFileError
from bgcrane.io.seed_published import Formula
from bgcrane.numerics.spatial import spatial_inertia_world

from ..engines.mujoco_terms import joint_space_terms
from ..engines.pinocchio_backend import PinocchioModel
from ..engines.urdf_mujoco import derive
from .formula_bind import _AXES, bind
from .formula_file import _QUANTITY, FUNCTIONS, FormulaFile
from .formula_units import _unit_text, dimension_of, expected_unit
from .latex import to_latex
from .search import Case, _error, judge

__all__ = ["audit_formulas"]

#: Seconds the audit of one file may take; the formulas after are reported as not evaluated.
AUDIT_BUDGET_S = 120.0


def _references(ff: FormulaFile, q, qd, qdd, mjcf: str | None):
    """Every quantity at the states from Pinocchio, the native model and MuJoCo (None where
    it does not give it): name → dict engine → array (S, ...)."""

    model = ff.model
    pin_model = PinocchioModel(model.urdf_path, model.joint_names)
    acc = qdd if ff.qdd else np.zeros_like(q)
    out = {}
    for engine, src in (("pinocchio", pin_model), ("native", model)):
        m = src.mass_matrix(q)
        c = src.coriolis_matrix(q, qd)
        g = src.gravity_torque(q)
        t = src.kinetic_energy(q, qd)
        v = src.potential_energy(q)
        out[engine] = {
            "M": m,
            "C": c,
            "Cqd": np.einsum("bij,bj->bi", c, qd),
            "g": g,
            "tau": src.inverse_dynamics(q, qd, acc),
            "T": t,
            "V": v,
            "L": t - v,
            "tip": src.frame_position(q, ff.tip_frame),
            "J": src.frame_jacobian(q, ff.tip_frame),
        }
    if mjcf is not None:
        out["mujoco"] = joint_space_terms(mjcf, model.dof, q, qd, acc)
    return out


def _select(refs: dict, quantity: str):
    """The reference values of one quantity and the scale of its whole array."""
    m = _QUANTITY.match(quantity)
    if m["whole"]:
        arr = refs.get("M")
        return (None, None) if arr is None else (arr, float(np.abs(arr).max()))
    if m["energy"]:
        arr = refs.get(m["energy"])
        return (None, None) if arr is None else (arr, float(np.abs(arr).max()))
    if m["axis"]:
        arr = refs.get("tip")
        return (None, None) if arr is None else (arr[:, _AXES[m["axis"]]], float(np.abs(arr).max()))
    key = m["mat"] or m["vec"]
    arr = refs.get(key)
    if arr is None:
        return None, None
    if m["mat"]:
        return arr[:, int(m["i"]) - 1, int(m["j"]) - 1], float(np.abs(arr).max())
    return arr[:, int(m["k"]) - 1], float(np.abs(arr).max())


def _body_terms(ff: FormulaFile, q, qd, qdd, quantity):
    """The model's own terms the search may add: each link's translational and rotational
    share of M, T, V, g and τ (native model, per body), name → (values, description)."""

    m = _QUANTITY.match(quantity)
    what = m["whole"] or m["energy"] or m["mat"] or m["vec"]
    if what not in ("M", "T", "V", "L", "g", "tau"):
        return {}
    model = ff.model
    kin = model.kinematics(q)
    anc = model._ancestry
    grav = model.gravity_m_s2
    terms = {}
    for b, body in enumerate(model.chain.bodies):
        cols = kin.S * anc[None, :, b, None]  # (S, n, 6): the joints that move body b
        rot = kin.rotation[:, b]
        i_world = rot @ body.inertia_com @ np.swapaxes(rot, 1, 2)
        parts = {
            "translation": spatial_inertia_world(
                body.mass_kg, kin.com[:, b], np.zeros((len(q), 3, 3))
            ),
            "rotation": spatial_inertia_world(0.0, kin.com[:, b], i_world),
        }
        f = np.zeros((len(q), 6))
        f[:, :3] = body.mass_kg * grav
        f[:, 3:] = np.cross(kin.com[:, b], f[:, :3])
        g_b = -np.einsum("bax,bx->ba", cols, f)
        v_b = -body.mass_kg * (kin.com[:, b] @ grav)
        for part, inertia in parts.items():
            mb = cols @ inertia @ np.swapaxes(cols, 1, 2)
            t_b = 0.5 * np.einsum("bi,bij,bj->b", qd, mb, qd)
            value = {
                "M": mb,
                "T": t_b,
                "L": t_b,
                "tau": np.einsum("bij,bj->bi", mb, qdd) if ff.qdd else None,
            }.get(what)
            if m["mat"] and value is not None:
                value = value[:, int(m["i"]) - 1, int(m["j"]) - 1]
            elif m["vec"] and value is not None:
                value = value[:, int(m["k"]) - 1]
            if value is not None and np.abs(value).max() > 0:
                terms[f"_{body.name}_{part}"] = (value, f"the {part} share of link '{body.name}'")
        if body.mass_kg > 0:
            value = {"V": v_b, "L": -v_b, "g": g_b, "tau": g_b}.get(what)
            if m["vec"] and value is not None:
                value = value[:, int(m["k"]) - 1]
            if value is not None and np.abs(value).max() > 0:
                terms[f"_{body.name}_weight"] = (value, f"the weight share of link '{body.name}'")
    return {k: v for k, v in terms.items() if k.replace("_", "a").isidentifier()}


def swap_pairs(names) -> list[tuple[str, str]]:
    """Symbols that may stand for each other: the same letters with other digits (``m1`` ↔
    ``m2``, ``dtheta1`` ↔ ``dtheta2``, ``c1`` ↔ ``c12``), and ``sin`` ↔ ``cos``."""
    names = sorted(set(names))
    pairs = [("sin", "cos")]
    for a, b in itertools.combinations(names, 2):
        if re.sub(r"\d+", "#", a) == re.sub(r"\d+", "#", b) and re.search(r"\d", a):
            pairs.append((a, b))
    return pairs


# ---------------------------------------------------------------------------- the audit
def audit_formulas(
    ff: FormulaFile,
    *,
    samples: int = 24,
    seed: int = 0,
    mujoco: bool = True,
    budget_s: float = AUDIT_BUDGET_S,
) -> list[dict]:
    """Judge every formula of the file (module docstring). Once ``budget_s`` seconds have
    passed, the formulas left are not evaluated: each is ``incomplete``, saying so.

    Returns:
        One dict per formula: ``name``, ``quantity``, ``source``, ``printed``, ``expr``,
        ``verdict``, ``error``, ``explanation``, ``correction``, ``corrected`` (the corrected
        formula in the user's notation: LaTeX for a LaTeX formula), ``units`` (the dimensional
        finding, or None), ``references`` (error against each engine).
    """

    model = ff.model
    rng = np.random.default_rng(seed)
    q, qd, _ = model.random_state(rng, samples)
    qdd = rng.uniform(-2.0, 2.0, q.shape)
    values, units, problems = bind(ff, q, qd, qdd)
    mjcf = _mujoco_copy(ff) if mujoco else None
    refs = _references(ff, q, qd, qdd, mjcf)
    pairs = swap_pairs([*values, *(n for f in ff.formulas if f.expr for n in _names(f.expr))])
    rows = []
    deadline = time.monotonic() + budget_s
    for f in ff.formulas:
        row = {
            "name": f.name,
            "quantity": f.quantity,
            "source": f.source,
            "printed": f.text,
            "expr": f.expr,
            "verdict": "incomplete",
            "error": None,
            "explanation": "",
            "correction": None,
            "corrected": None,
            "units": None,
            "references": {},
        }
        rows.append(row)
        if time.monotonic() > deadline:
            row["explanation"] = (
                f"Not evaluated: the audit of this file ran past its time budget of {budget_s:g} s."
            )
            continue
        if f.problem:
            row["explanation"] = f.problem + "."
            continue
        used = _names(f.expr)
        undefined = [n for n in used if n not in values]
        if undefined:
            n = undefined[0]
            row["explanation"] = (
                f"Uses `{n}`: {problems[n]}."
                if n in problems
                else f"Uses `{n}`, which the file does not define."
            )
            continue
        try:
            unit = dimension_of(f.expr, units)
        except ValueError as exc:
            row["units"] = f"terms of different units: {exc}"
            unit = None
        want = expected_unit(f.quantity, model)
        if row["units"] is None and unit is not None and want is not None and unit != want:
            row["units"] = (
                f"the formula is in {_unit_text(unit)}, {f.quantity} in {_unit_text(want)}"
            )
        reference, scale = _select(refs["pinocchio"], f.quantity)
        extra = _body_terms(ff, q, qd, qdd, f.quantity)
        symbols = dict(values)
        symbols.update({k: v for k, (v, _) in extra.items()})
        case = Case(
            symbols=symbols,
            reference=reference,
            source="Pinocchio",
            scale=scale or 1.0,
            up_to_constant=f.quantity in ("V", "L"),
            extra_terms={k: d for k, (_, d) in extra.items()},
        )
        formula = Formula(
            id=f.name,
            section="",
            quantity=f.quantity,
            printed=f.text,
            expr=f.expr,
            reading="",
            system="user",
        )
        outcome = judge(formula, case, swap_pairs=pairs, available=["sin", "cos"])
        for engine, table in refs.items():
            ref_e, _ = _select(table, f.quantity)
            if ref_e is None:
                continue
            try:
                with np.errstate(all="ignore"):
                    value = formula.evaluate(values)
                row["references"][engine] = _error(
                    value,
                    Case(
                        symbols=values,
                        reference=ref_e,
                        source=engine,
                        scale=scale or 1.0,
                        up_to_constant=case.up_to_constant,
                    ),
                )
            except BgcraneError:
                row["references"][engine] = None
        verdict = outcome.verdict
        explanation = outcome.explanation
        if row["units"]:
            explanation = f"Dimensions: {row['units']}. " + explanation
            if verdict == "agrees":  # a unit-less number hides it: still flag it
                verdict = "disagrees"
        row.update(
            verdict=verdict,
            error=outcome.error,
            explanation=explanation,
            correction=outcome.correction,
        )
        if outcome.corrected_expr:
            fixed = ast.unparse(ast.parse(outcome.corrected_expr, mode="eval"))
            if f.source == "latex":
                names = dict(f.names)
                names.update(
                    {k: r"\mathrm{" + k.strip("_").replace("_", r"\_") + "}" for k in extra}
                )
                try:
                    row["corrected"] = to_latex(fixed, names)
                except Exception:  # SymPy cannot print it: give the expression
                    row["corrected"] = fixed
            else:
                row["corrected"] = fixed
        if outcome.error is not None and not math.isfinite(outcome.error):
            row["error"] = None
    return rows


def _names(expr: str) -> set[str]:
    """The symbols an expression uses (functions, ``pi`` and the matrix helper excluded)."""
    tree = ast.parse(expr, mode="eval")
    return (
        {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)} - set(FUNCTIONS) - {"pi", "mat"}
    )


def _mujoco_copy(ff: FormulaFile) -> str | None:
    """MuJoCo's import of the robot file (a temporary copy), or None when it refuses it."""

    folder = Path(tempfile.mkdtemp(prefix="bgcrane-formulas-"))
    target = folder / f"{ff.urdf.stem}.mujoco.urdf"
    try:
        derive(ff.urdf, target)
    except ModelFileError:
        return None
    return str(target)
