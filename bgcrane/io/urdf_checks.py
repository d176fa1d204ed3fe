"""The checks of a URDF's XML that yourdfpy does not make (it fills missing values with defaults).

:func:`_check_raw_tree` runs on the parsed tree before yourdfpy sees it: the root, names, every
numeric attribute (finite, well written), masses, inertias, joint types, axes and limits, and
the bounds (:data:`MAX_LINKS`, :data:`MAX_DOF`), each refusal one line naming file, element
and value. The tree walk and the bodies are :mod:`bgcrane.io.urdf`'s.
"""

from __future__ import annotations

import numpy as np

from bgcrane.errors import ModelFileError, ModelStructureError
from bgcrane.io.xmlfile import _numbers

__all__ = ["MAX_DOF", "MAX_LINKS", "MOVING_TYPES", "UNSUPPORTED_TYPES", "URDF_NUMERIC_ATTRIBUTES"]

#: Joint types that move and are supported.
MOVING_TYPES = ("revolute", "continuous", "prismatic")
#: Joint types that URDF defines but a fixed-base tree of 1-DOF joints cannot hold.
UNSUPPORTED_TYPES = ("floating", "planar")
#: Most moving joints accepted: arms have up to ~10, humanoids and hands 30-60; dM/dq grows as
#: n^3 per state (64^3 doubles = 2 MB), so Model takes large batches in chunks
#: (bgcrane.rigid.model.DM_DOUBLES) and a file cannot ask for more.
MAX_DOF = 64
#: Most links accepted: bounds the loader's time and memory whatever the file holds.
MAX_LINKS = 4096
#: Numeric attributes of the URDF elements below <link>, <joint> and <material>, with the count
#: of numbers each holds (None: any count); every one must be finite even if bgcrane ignores it.
URDF_NUMERIC_ATTRIBUTES = {
    "xyz": 3,
    "rpy": 3,
    "value": 1,
    "ixx": 1,
    "ixy": 1,
    "ixz": 1,
    "iyy": 1,
    "iyz": 1,
    "izz": 1,
    "size": 3,
    "radius": 1,
    "length": 1,
    "scale": None,  # mesh scale: one or three numbers in the wild
    "rgba": 4,
    "rising": 1,
    "falling": 1,
    "damping": 1,
    "friction": 1,
    "lower": 1,
    "upper": 1,
    "effort": 1,
    "velocity": 1,
    "multiplier": 1,
    "offset": 1,
    "soft_lower_limit": 1,
    "soft_upper_limit": 1,
    "k_position": 1,
    "k_velocity": 1,
}


def _element_path(el, top) -> str:
    """``link 'a' / visual / geometry / box`` for an element below a named ``top`` element."""
    parts = []
    while el is not None and el is not top:
        parts.append(el.tag)
        el = el.getparent()
    name = top.get("name")
    head = f"{top.tag} '{name}'" if name else top.tag
    return " / ".join([head, *reversed(parts)])


def _check_every_number(path, root) -> None:
    """Every numeric attribute below <link>, <joint> and <material> is finite and well written,
    including those bgcrane does not use (visual geometry, dynamics, mimic, colours): a file
    holding NaN anywhere is not trusted. Extension elements (<gazebo>, <transmission>) are
    left alone."""
    for top in root:
        if top.tag not in ("link", "joint", "material"):
            continue
        for el in top.iter():
            if not isinstance(el.tag, str):
                continue
            for key, text in el.attrib.items():
                if key in URDF_NUMERIC_ATTRIBUTES:
                    where = f"{_element_path(el, top)} / {key}"
                    count = URDF_NUMERIC_ATTRIBUTES[key]
                    _numbers(path, where, text, count, default="", bound=False)


def _check_raw_tree(path, root) -> None:
    """Checks that yourdfpy does not make (it fills missing values with defaults)."""
    if root.tag != "robot":
        raise ModelFileError(
            path, "the root element of a URDF must be <robot>", element=f"<{root.tag}>"
        )
    if not root.get("name"):
        raise ModelFileError(path, "the <robot> element needs a name attribute", element="<robot>")
    links = root.findall("link")
    if len(links) > MAX_LINKS:
        raise ModelStructureError(
            path,
            f"more than {MAX_LINKS} links; not a serial chain bgcrane can check",
            value=len(links),
        )
    seen: set[str] = set()
    for link in links:
        lname = link.get("name")
        if not lname:
            raise ModelFileError(path, "a <link> has no name", element="link")
        if lname in seen:
            raise ModelFileError(
                path, "two links have the same name; rename one", element=f"link '{lname}'"
            )
        seen.add(lname)
    _check_every_number(path, root)
    for link in links:
        lname = link.get("name")
        for inertial in link.findall("inertial"):
            where = f"link '{lname}' / inertial"
            mass = inertial.find("mass")
            if mass is None or mass.get("value") is None:
                raise ModelFileError(path, "an <inertial> needs <mass value=...>", element=where)
            m = _numbers(path, f"{where} / mass", mass.get("value"), 1, default="0")[0]
            if m < 0:
                raise ModelFileError(
                    path,
                    "mass must not be negative; a massless frame has no <inertial> at all",
                    element=f"{where} / mass",
                    value=float(m),
                )
            inertia = inertial.find("inertia")
            if inertia is None:
                raise ModelFileError(
                    path, "an <inertial> needs an <inertia> element", element=where
                )
            for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
                if inertia.get(key) is None:
                    raise ModelFileError(
                        path, f"<inertia> lacks the attribute {key}", element=f"{where} / inertia"
                    )
                _numbers(path, f"{where} / inertia / {key}", inertia.get(key), 1, default="0")
            origin = inertial.find("origin")
            if origin is not None:
                _numbers(path, f"{where} / origin / xyz", origin.get("xyz"), 3, default="0 0 0")
                _numbers(path, f"{where} / origin / rpy", origin.get("rpy"), 3, default="0 0 0")
    seen = set()
    joints = root.findall("joint")
    moving = 0
    for joint in joints:
        jname = joint.get("name")
        if not jname:
            raise ModelFileError(path, "a <joint> has no name", element="joint")
        where = f"joint '{jname}'"
        if jname in seen:
            raise ModelFileError(path, "two joints have the same name; rename one", element=where)
        seen.add(jname)
        jtype = joint.get("type")
        if jtype in UNSUPPORTED_TYPES:
            raise ModelStructureError(
                path,
                f"a '{jtype}' joint inside the tree is not supported (a free-flying root is "
                "bgcrane.load(path, floating=True) / validate --floating, without this joint)",
                element=where,
                value=jtype,
            )
        if jtype not in (*MOVING_TYPES, "fixed"):
            raise ModelFileError(
                path,
                "unknown joint type (expected revolute, continuous, prismatic or fixed)",
                element=where,
                value=jtype,
            )
        for tag in ("parent", "child"):
            el = joint.find(tag)
            if el is None or not el.get("link"):
                raise ModelFileError(path, f"a joint needs <{tag} link=...>", element=where)
        origin = joint.find("origin")
        if origin is not None:
            _numbers(path, f"{where} / origin / xyz", origin.get("xyz"), 3, default="0 0 0")
            _numbers(path, f"{where} / origin / rpy", origin.get("rpy"), 3, default="0 0 0")
        axis_el = joint.find("axis")
        if jtype in MOVING_TYPES:
            axis = _numbers(
                path,
                f"{where} / axis",
                None if axis_el is None else axis_el.get("xyz"),
                3,
                default="1 0 0",
            )
            if np.linalg.norm(axis) < 1e-9:
                raise ModelFileError(
                    path,
                    "the joint axis has zero length; give the direction it turns or slides "
                    'about, e.g. <axis xyz="0 0 1"/>',
                    element=f"{where} / axis",
                    value=axis_el.get("xyz"),
                )
        if jtype in MOVING_TYPES:
            moving += 1
            if moving > MAX_DOF:
                raise ModelStructureError(
                    path,
                    f"more than {MAX_DOF} moving joints; bgcrane checks trees of at most "
                    f"{MAX_DOF} degrees of freedom",
                    element=where,
                )
        limit = joint.find("limit")
        if jtype in ("revolute", "prismatic") and (
            limit is None or limit.get("effort") is None or limit.get("velocity") is None
        ):
            raise ModelFileError(
                path,
                f"a {jtype} joint needs <limit effort=... velocity=...> (the URDF specification "
                "requires it, and Pinocchio's parser refuses the file without it); use a "
                "'continuous' joint for an unlimited revolute",
                element=f"{where} / limit",
            )
        if limit is not None:
            lim = {}
            for key in ("lower", "upper", "effort", "velocity"):
                if limit.get(key) is not None:
                    lim[key] = _numbers(
                        path, f"{where} / limit / {key}", limit.get(key), 1, default="0"
                    )[0]
            for key in ("effort", "velocity"):
                if lim.get(key, 0.0) < 0.0:
                    raise ModelFileError(
                        path,
                        f"the {key} limit must not be negative",
                        element=f"{where} / limit / {key}",
                        value=limit.get(key),
                    )
            if jtype != "continuous" and lim.get("lower", 0.0) > lim.get("upper", 0.0):
                raise ModelFileError(
                    path,
                    "the lower limit is above the upper limit; swap them",
                    element=f"{where} / limit",
                    value=f"lower={limit.get('lower', '0')} upper={limit.get('upper', '0')}",
                )
