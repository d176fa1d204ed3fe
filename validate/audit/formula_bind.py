"""A formula file's names bound to values: the coordinates at the sampled states, each symbol
from a number, a quantity of the robot file (``link1.mass``, ``joint2.origin.z``) or an
expression of other symbols, with its unit."""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import numpy as np

from bgcrane.io.seed_published import HELPERS, FormulaOverflowError, as_floats
from bgcrane.io.xmlfile import parse_xml_safely
from bgcrane.numerics.spatial import axis_rotation

from .formula_file import DIMENSIONLESS, FUNCTIONS, KG, M_, FormulaFile, expression_problem
from .formula_units import dimension_of

__all__ = ["bind"]


@functools.lru_cache(maxsize=16)
def _urdf_tables(urdf: Path):
    """Raw URDF values: link → (mass, com xyz, inertia 3×3 about the COM in link axes); joint →
    (origin xyz, rpy, axis)."""

    root, _ = parse_xml_safely(urdf)

    def nums(el, attr, default):
        text = el.get(attr) if el is not None else None
        return np.array([float(x) for x in text.split()]) if text else np.array(default, float)

    def rpy_matrix(rpy):
        r, p, y = rpy
        return (
            axis_rotation(np.array([0, 0, 1.0]), y)
            @ axis_rotation(np.array([0, 1.0, 0]), p)
            @ axis_rotation(np.array([1.0, 0, 0]), r)
        )

    links, joints = {}, {}
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            links[link.get("name")] = (0.0, np.zeros(3), np.zeros((3, 3)))
            continue
        origin = inertial.find("origin")
        mass_el = inertial.find("mass")
        mass = float(mass_el.get("value")) if mass_el is not None else 0.0
        tensor_el = inertial.find("inertia")

        def get(k, el=tensor_el):
            return float(el.get(k, 0.0)) if el is not None else 0.0

        tensor = np.array(
            [
                [get("ixx"), get("ixy"), get("ixz")],
                [get("ixy"), get("iyy"), get("iyz")],
                [get("ixz"), get("iyz"), get("izz")],
            ]
        )
        rot = rpy_matrix(nums(origin, "rpy", [0, 0, 0]))
        links[link.get("name")] = (mass, nums(origin, "xyz", [0, 0, 0]), rot @ tensor @ rot.T)
    for joint in root.findall("joint"):
        origin = joint.find("origin")
        joints[joint.get("name")] = (
            nums(origin, "xyz", [0, 0, 0]),
            nums(origin, "rpy", [0, 0, 0]),
            nums(joint.find("axis"), "xyz", [1, 0, 0]),
        )
    return links, joints


_AXES = {"x": 0, "y": 1, "z": 2}
_INERTIA = {
    "ixx": (0, 0),
    "iyy": (1, 1),
    "izz": (2, 2),
    "ixy": (0, 1),
    "ixz": (0, 2),
    "iyz": (1, 2),
}


def _model_quantity(text: str, links, joints):
    """(value, unit) of ``link.mass``, ``link.com.x``, ``link.inertia.iyy``, ``joint.origin.z``,
    ``joint.origin.roll|pitch|yaw``, ``joint.axis.x``; None when ``text`` is not of that form
    (an expression); a str saying what is wrong when it names something that does not exist."""
    parts = text.strip().split(".")
    if len(parts) < 2 or not all(p.isidentifier() for p in parts):
        return None
    owner = parts[0]
    if owner in links:
        mass, com, inertia = links[owner]
        if parts[1:] == ["mass"]:
            return mass, KG
        if len(parts) == 3 and parts[1] == "com" and parts[2] in _AXES:
            return float(com[_AXES[parts[2]]]), M_
        if len(parts) == 3 and parts[1] == "inertia" and parts[2] in _INERTIA:
            return float(inertia[_INERTIA[parts[2]]]), (1, 2, 0)
        return (
            f"link '{owner}' has no quantity '{'.'.join(parts[1:])}' "
            "(mass, com.x|y|z, inertia.ixx|iyy|izz|ixy|ixz|iyz)"
        )
    if owner in joints:
        xyz, rpy, axis = joints[owner]
        if len(parts) == 3 and parts[1] == "origin" and parts[2] in _AXES:
            return float(xyz[_AXES[parts[2]]]), M_
        if len(parts) == 3 and parts[1] == "origin" and parts[2] in ("roll", "pitch", "yaw"):
            return float(rpy[("roll", "pitch", "yaw").index(parts[2])]), DIMENSIONLESS
        if len(parts) == 3 and parts[1] == "axis" and parts[2] in _AXES:
            return float(axis[_AXES[parts[2]]]), DIMENSIONLESS
        return (
            f"joint '{owner}' has no quantity '{'.'.join(parts[1:])}' "
            "(origin.x|y|z|roll|pitch|yaw, axis.x|y|z)"
        )
    if len(parts) >= 2 and parts[1] in ("mass", "com", "inertia", "origin", "axis"):
        return f"'{owner}' is neither a link nor a joint of the robot file"
    return None


def bind(ff: FormulaFile, q, qd, qdd):
    """Every name's value and unit at the states: (values, units, problems), values arrays of
    shape (S,) or floats, units (kg, m, s) exponents or None (unknown), problems name →
    why the name has no value."""

    links, joints = _urdf_tables(ff.urdf)
    values: dict[str, object] = {}
    units: dict[str, tuple | None] = {}
    problems: dict[str, str] = {}
    for k, joint in enumerate(ff.model.chain.joints):
        angle = joint.is_revolute
        for names, arr, unit in (
            (ff.q, q, DIMENSIONLESS if angle else M_),
            (ff.qd, qd, (0, 0, -1) if angle else (0, 1, -1)),
            (ff.qdd, qdd, (0, 0, -2) if angle else (0, 1, -2)),
        ):
            if names:
                values[names[k]] = arr[:, k]
                units[names[k]] = unit
    pending = {}
    for name, spec in ff.symbols.items():
        if isinstance(spec, tuple):
            values[name], units[name] = spec
        elif isinstance(spec, int | float):
            values[name], units[name] = float(spec), None
        else:
            found = _model_quantity(spec, links, joints)
            if isinstance(found, tuple):
                values[name], units[name] = found
            elif isinstance(found, str):
                problems[name] = found
            else:
                pending[name] = spec
    # Expressions of other symbols, in any order (a cycle is a problem).
    helpers = dict(HELPERS)
    while pending:
        progress = False
        for name, spec in list(pending.items()):
            try:
                tree = ast.parse(spec, mode="eval")
            except SyntaxError:
                problems[name] = f"cannot be read: {spec!r}"
                del pending[name]
                continue
            bad = expression_problem(tree)
            if bad:  # nothing but arithmetic is ever evaluated
                problems[name] = bad
                del pending[name]
                continue
            used = (
                {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)} - set(FUNCTIONS) - {"pi"}
            )
            missing = [u for u in used if u not in values]
            if any(u in problems for u in missing):
                bad = next(u for u in missing if u in problems)
                problems[name] = f"uses '{bad}': {problems[bad]}"
                del pending[name]
                continue
            if any(u not in pending for u in missing):
                bad = next(u for u in missing if u not in pending)
                problems[name] = f"uses '{bad}', which is not defined"
                del pending[name]
                continue
            if missing:
                continue
            try:  # in floating point, as every formula (as_floats)
                with np.errstate(all="ignore"):
                    value = eval(
                        compile(as_floats(tree), name, "eval"),
                        {"__builtins__": {}},
                        {**helpers, **values},
                    )
                if not np.all(np.isfinite(np.asarray(value, dtype=float))):
                    raise OverflowError("not finite (inf or NaN)")
            except (OverflowError, FormulaOverflowError) as exc:
                problems[name] = f"its definition overflows ({exc})"
                del pending[name]
                continue
            values[name] = value
            try:
                units[name] = dimension_of(spec, units)
            except ValueError:
                units[name] = None
            del pending[name]
            progress = True
        if not progress and pending:
            for name in pending:
                problems[name] = "its definition is circular"
            break
    return values, units, problems
