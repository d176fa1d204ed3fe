"""Each MJCF body's mass, inertia and shape, as the file writes them and as MuJoCo compiles them.

The inertia check of :mod:`bgcrane.rigid.plausibility` judges numbers; for an MJCF there are two
sets of them, and they need not agree:

* **as the file writes them**: each body's ``<inertial pos quat|axisangle|xyaxes|zaxis|euler
  mass diaginertia|fullinertia>``, read here from the XML (never through MuJoCo), in the body
  frame, with the ``<compiler angle>`` (default ``degree``) and ``eulerseq`` (default ``xyz``)
  of every ``<compiler>`` element in file order (later ones override). ``<default>`` classes
  hold no inertial. A tensor MuJoCo refuses (a ``fullinertia`` that is not positive definite, a
  ``diaginertia`` against the triangle inequality) or changes (``balanceinertia="true"``,
  ``boundmass``, ``boundinertia``, ``settotalmass``) is kept as written, so that
  :func:`bgcrane.rigid.plausibility.realizability` reports it;
* **as MuJoCo compiles them** (``mujoco.MjModel.from_xml_path``): ``body_mass``,
  ``body_ipos``, and ``body_inertia`` (principal moments) about ``body_iquat`` (principal axes,
  w, x, y, z), turned into the body-frame tensor R diag(I) Rᵀ. A body without ``<inertial>``
  under ``inertiafromgeom="auto"`` (MuJoCo's default), and every body under ``"true"``, has only
  these: MuJoCo computed them from its geoms.

What MuJoCo does with inertias (mujoco 4.2.0, probed; ``tests/test_mjcf_links.py`` holds each
fact to the installed version): it refuses a non-positive-definite ``fullinertia`` ("inertia
must have positive eigenvalues", even with ``boundinertia`` > 0), a tensor that breaks
A + B >= C by a single ulp ("use 'balanceinertia' to fix"; :data:`bgcrane.rigid.plausibility.
REALIZABILITY_TOL` forgives 1e-6 of printed digits), and a moving body whose mass or a moment is
below mjMINVAL; ``balanceinertia="true"`` sets all three moments to their mean where the
inequality fails; a ``fullinertia`` with an orientation attribute is a schema error. Its
eigen-decomposition of a ``fullinertia`` gives back the tensor to 3.7e-15 of its largest entry
(400 random tensors, 1e-9 to 1 anisotropy; the Franka Panda's: 1.9e-15).

Shapes: each body's geoms, from the compiled model (``geom_pos``, ``geom_quat``, ``geom_size``,
and for a mesh ``mesh_vert``/``mesh_face``, which MuJoCo has scaled, centred and rotated into the
geom's frame), as trimesh meshes in the body frame, with the body's span (its joint's anchor and
its child bodies' joint anchors). When MuJoCo refuses the file, the geoms come from a copy
compiled with every inertia replaced by a valid one (geoms, frames and meshes untouched).
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path

import mujoco
import numpy as np

from bgcrane.errors import ModelFileError
from bgcrane.io.xmlfile import parse_xml_safely
from bgcrane.rigid.plausibility import LinkMass, LinkShape, shape_from_meshes

__all__ = ["COMPILED_REL_TOL", "MjcfLinks", "mjcf_links", "orientation"]

#: Largest difference between the file's and MuJoCo's compiled inertia counted as the same
#: tensor, relative to the largest entry (and for the mass and the centre of mass, to the value
#: and to 1 m). Measured: MuJoCo's eigen-decomposition of a ``fullinertia`` and the rotation
#: back differ from the written tensor by at most 3.7e-15 (400 random tensors) and a
#: ``diaginertia`` comes back exactly; 1e-12 leaves a factor of 250 and is far below any change
#: a compiler setting makes that matters to the dynamics.
COMPILED_REL_TOL = 1e-12
#: Compiler settings under which MuJoCo changes an explicit inertia (named when one differs).
_CHANGING = ("balanceinertia", "boundmass", "boundinertia", "settotalmass", "fusestatic")


@dataclass(frozen=True)
class MjcfLinks:
    """An MJCF file's bodies for the inertia check.

    Attributes:
        masses: each body's mass as the check should judge it, in file order: the file's
            ``<inertial>`` where MuJoCo uses it (or would, had it compiled the file), otherwise
            MuJoCo's values computed from the geoms (``where`` ends in ``geoms (MuJoCo)``).
            Bodies with neither (no ``<inertial>``, no mass from geoms) are left out.
        shapes: body name → its geoms and span in the body frame (every body MuJoCo compiled).
        notes: what was read how, and what could not be read.
        engine: what MuJoCo did: its version, whether it compiled the file (its error message
            when not), and whether any compiled inertia differs from the file's.
        compiled: body name → MuJoCo's compiled mass, centre of mass and tensor, in the file's
            body frame (empty when MuJoCo refused the file).
    """

    masses: list[LinkMass]
    shapes: dict[str, LinkShape]
    notes: list[str]
    engine: str
    compiled: dict[str, LinkMass] = field(default_factory=dict)


@dataclass
class _Compiler:
    degree: bool = True
    eulerseq: str = "xyz"
    inertiafromgeom: str = "auto"
    set: dict[str, str] = field(default_factory=dict)  # the inertia-changing settings written


@dataclass
class _Body:
    name: str
    element: object
    inertial: LinkMass | None  # as the file writes it


# --- the file --------------------------------------------------------------------------


def _compiler(root) -> _Compiler:
    out = _Compiler()
    for el in root.iter("compiler"):
        if el.get("angle") is not None:
            out.degree = el.get("angle") != "radian"
        if el.get("eulerseq") is not None:
            out.eulerseq = el.get("eulerseq")
        if el.get("inertiafromgeom") is not None:
            out.inertiafromgeom = el.get("inertiafromgeom")
        for key in _CHANGING:
            if el.get(key) is not None:
                out.set[key] = el.get(key)
    return out


def _numbers(path, el, key: str, count: int, where: str) -> np.ndarray | None:
    text = el.get(key)
    if text is None:
        return None
    try:
        values = np.array([float(t) for t in text.split()], dtype=float)
    except ValueError:
        raise ModelFileError(
            path, "not a list of numbers", element=f"{where} / {key}", value=text
        ) from None
    if values.size < count:
        raise ModelFileError(path, f"needs {count} numbers", element=f"{where} / {key}", value=text)
    return values[:count]


def _quat_to_matrix(q) -> np.ndarray:
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _axis_angle(axis, angle: float) -> np.ndarray:
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])


def _qmul(a, b) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def orientation(
    el, *, degree: bool = True, eulerseq: str = "xyz", path: str | os.PathLike = "", where=""
) -> np.ndarray:
    """The rotation an MJCF element's orientation attribute gives, as MuJoCo reads it.

    ``quat`` (w, x, y, z, normalized), ``axisangle`` (axis normalized, angle in the compiler's
    unit), ``xyaxes`` (y made orthogonal to x, z = x × y), ``zaxis`` (the shortest rotation of
    +z onto it), ``euler`` (the compiler's unit and ``eulerseq``: a lower-case axis rotates
    with the frame, an upper-case one is fixed); none: identity.

    Args:
        el: the element (``<inertial>``, ``<body>``, ``<geom>``...).
        degree: the compiler's ``angle`` is ``degree`` (MJCF's default).
        eulerseq: the compiler's ``eulerseq``.
        path, where: for messages.

    Returns:
        The rotation matrix, shape (3, 3): columns are the element's axes in its parent frame.
    """
    unit = math.pi / 180 if degree else 1.0
    q = _numbers(path, el, "quat", 4, where)
    if q is not None:
        return _quat_to_matrix(q)
    aa = _numbers(path, el, "axisangle", 4, where)
    if aa is not None:
        return _quat_to_matrix(_axis_angle(aa[:3], aa[3] * unit))
    xy = _numbers(path, el, "xyaxes", 6, where)
    if xy is not None:
        x = xy[:3] / np.linalg.norm(xy[:3])
        y = xy[3:] - (xy[3:] @ x) * x
        y = y / np.linalg.norm(y)
        return np.column_stack([x, y, np.cross(x, y)])
    z = _numbers(path, el, "zaxis", 3, where)
    if z is not None:
        z = z / np.linalg.norm(z)
        axis = np.cross([0.0, 0.0, 1.0], z)
        s = float(np.linalg.norm(axis))
        if s < 1e-10:
            axis, s = np.array([1.0, 0.0, 0.0]), 0.0
        return _quat_to_matrix(_axis_angle(axis, math.atan2(s, z[2])))
    eu = _numbers(path, el, "euler", 3, where)
    if eu is not None:
        if len(eulerseq) != 3 or any(c not in "xyzXYZ" for c in eulerseq):
            raise ModelFileError(path, "eulerseq must be 3 of x, y, z, X, Y, Z", value=eulerseq)
        quat = np.array([1.0, 0.0, 0.0, 0.0])
        for c, angle in zip(eulerseq, eu * unit, strict=True):
            step = _axis_angle(np.eye(3)["xyz".index(c.lower())], float(angle))
            quat = _qmul(quat, step) if c.islower() else _qmul(step, quat)
        return _quat_to_matrix(quat)
    return np.eye(3)


def _file_inertial(path, el, name: str, comp: _Compiler) -> LinkMass:
    where = f"body '{name}' / inertial"
    mass_v = _numbers(path, el, "mass", 1, where)
    pos = _numbers(path, el, "pos", 3, where)
    rot = orientation(el, degree=comp.degree, eulerseq=comp.eulerseq, path=path, where=where)
    full = _numbers(path, el, "fullinertia", 6, where)
    diag = _numbers(path, el, "diaginertia", 3, where)
    if full is not None:  # M11 M22 M33 M12 M13 M23, in the body frame (no orientation allowed)
        a, b, c, d, e, f = full
        tensor = np.array([[a, d, e], [d, b, f], [e, f, c]])
    elif diag is not None:
        tensor = rot @ np.diag(diag) @ rot.T
    else:
        tensor = np.zeros((3, 3))
    return LinkMass(
        name,
        float(mass_v[0]) if mass_v is not None else 0.0,
        pos if pos is not None else np.zeros(3),
        tensor,
        where,
    )


def _file_bodies(path, root, comp: _Compiler) -> list[_Body]:
    out = []
    for world in root.iter("worldbody"):
        for el in world.iter("body"):
            name = el.get("name") or f"body {len(out) + 1}"
            inertial = el.find("inertial")
            mass = None if inertial is None else _file_inertial(path, inertial, name, comp)
            out.append(_Body(name, el, mass))
    return out


# --- MuJoCo ----------------------------------------------------------------------------


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def _compile(path: Path):
    """(model or None, MuJoCo's error message, its first warning)."""

    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        try:
            model = mujoco.MjModel.from_xml_path(str(path))
        except ValueError as exc:
            return None, _one_line(exc), ""
    return model, "", _one_line(seen[0].message) if seen else ""


def _spec_compile(path: Path, *, valid_inertia: bool):
    """The file compiled through MjSpec with free-body alignment off and, if asked, every
    body's inertia replaced by a valid one: geoms and frames as MuJoCo makes them."""

    spec = mujoco.MjSpec.from_file(str(path))
    spec.compiler.alignfree = False
    for joint in spec.joints:
        joint.align = mujoco.mjtAlignFree.mjALIGNFREE_FALSE
    if valid_inertia:
        spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
        spec.compiler.balanceinertia = True
        for body in spec.bodies:
            if body.id == spec.worldbody.id:
                continue
            body.explicitinertial = True
            body.mass = 1.0
            body.ipos = [0.0, 0.0, 0.0]
            body.iquat = [1.0, 0.0, 0.0, 0.0]
            body.fullinertia = [math.nan] * 6
            body.inertia = [1.0, 1.0, 1.0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return spec.compile()


def _wants_alignment(path: Path) -> bool:

    spec = mujoco.MjSpec.from_file(str(path))
    return bool(spec.compiler.alignfree) or any(
        j.align == mujoco.mjtAlignFree.mjALIGNFREE_TRUE for j in spec.joints
    )


def _compiled_mass(m, b: int, name: str, where: str) -> LinkMass:
    rot = _quat_to_matrix(m.body_iquat[b])
    return LinkMass(
        name,
        float(m.body_mass[b]),
        np.array(m.body_ipos[b], dtype=float),
        rot @ np.diag(np.asarray(m.body_inertia[b], dtype=float)) @ rot.T,
        where,
    )


def _pair(bodies: list[_Body], m) -> dict[int, int]:
    """File body index → MuJoCo body id: by order when the counts and names agree (MuJoCo
    numbers bodies in file order, frames included: probed), else by name."""

    if len(bodies) == m.nbody - 1 and all(
        b.element.get("name") in (None, m.body(i + 1).name) for i, b in enumerate(bodies)
    ):
        return {i: i + 1 for i in range(len(bodies))}
    out = {}
    for i, b in enumerate(bodies):
        if b.element.get("name"):
            bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b.element.get("name"))
            if bid > 0:
                out[i] = bid
    return out


def _differs(a: LinkMass, b: LinkMass) -> bool:
    scale = max(float(np.max(np.abs(a.inertia_com))), float(np.max(np.abs(b.inertia_com))))
    return bool(
        abs(a.mass_kg - b.mass_kg) > COMPILED_REL_TOL * max(abs(a.mass_kg), 1e-300)
        or np.max(np.abs(a.com_m - b.com_m)) > COMPILED_REL_TOL * max(1.0, np.max(np.abs(a.com_m)))
        or np.max(np.abs(a.inertia_com - b.inertia_com)) > COMPILED_REL_TOL * scale
    )


def _quoted(names) -> str:
    return ", ".join(f"'{n}'" for n in names)


def _moments(link: LinkMass) -> str:
    lam = np.linalg.eigvalsh(0.5 * (link.inertia_com + link.inertia_com.T))
    return ", ".join(f"{x:.6g}" for x in lam)


# --- shapes ----------------------------------------------------------------------------


def _geom_mesh(m, g: int, notes: list[str], body: str):
    import trimesh

    kind = int(m.geom_type[g])
    size = np.asarray(m.geom_size[g], dtype=float)
    T = mujoco.mjtGeom
    if kind == T.mjGEOM_PLANE:
        return None
    if kind == T.mjGEOM_SPHERE:
        mesh = trimesh.creation.icosphere(subdivisions=3, radius=size[0])
    elif kind == T.mjGEOM_CAPSULE:
        mesh = trimesh.creation.capsule(height=2 * size[1], radius=size[0])
    elif kind == T.mjGEOM_CYLINDER:
        mesh = trimesh.creation.cylinder(radius=size[0], height=2 * size[1], sections=64)
    elif kind == T.mjGEOM_BOX:
        mesh = trimesh.creation.box(extents=2 * size)
    elif kind == T.mjGEOM_ELLIPSOID:
        mesh = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
        mesh.apply_scale(size)
    elif kind == T.mjGEOM_MESH:
        d = int(m.geom_dataid[g])
        va, vn = int(m.mesh_vertadr[d]), int(m.mesh_vertnum[d])
        fa, fn = int(m.mesh_faceadr[d]), int(m.mesh_facenum[d])
        mesh = trimesh.Trimesh(
            vertices=np.asarray(m.mesh_vert[va : va + vn], dtype=float),
            faces=np.asarray(m.mesh_face[fa : fa + fn]),
            process=False,
        )
    else:
        notes.append(f"body '{body}': geom {g} of type {T(kind).name} not drawn")
        return None
    pose = np.eye(4)
    pose[:3, :3] = _quat_to_matrix(m.geom_quat[g])
    pose[:3, 3] = m.geom_pos[g]
    mesh.apply_transform(pose)
    return mesh


def _anchor(m, b: int) -> np.ndarray | None:
    """Where body b hangs from its parent, in b's frame: its first joint's anchor, the frame's
    origin for a welded body, None for a body on a free joint."""

    if m.body_jntnum[b] == 0:
        return np.zeros(3)
    j = int(m.body_jntadr[b])
    if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
        return None
    return np.array(m.jnt_pos[j], dtype=float)


def _shapes(m, names: dict[int, str], notes: list[str]) -> dict[str, LinkShape]:
    out = {}
    for b, name in names.items():
        span = []
        own = _anchor(m, b)
        if own is not None:
            span.append(own)
        for c in range(1, m.nbody):
            if c != b and m.body_parentid[c] == b:
                anchor = _anchor(m, c)
                if anchor is not None:
                    rot = _quat_to_matrix(m.body_quat[c])
                    span.append(np.asarray(m.body_pos[c], dtype=float) + rot @ anchor)
        span_m = np.array(span, dtype=float).reshape(-1, 3)
        sets: dict[str, list] = {"collision": [], "visual": []}
        body_notes: list[str] = []
        for g in range(m.ngeom):
            if m.geom_bodyid[g] != b:
                continue
            mesh = _geom_mesh(m, g, body_notes, name)
            if mesh is None or len(mesh.vertices) == 0:
                continue
            visual = m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0
            sets["visual" if visual else "collision"].append(mesh)
        notes.extend(body_notes)
        every = sets["collision"] + sets["visual"]
        if not every:
            out[name] = LinkShape(np.zeros((0, 3)), None, None, span_m, "", tuple(body_notes))
            continue
        source = "+".join(k for k in ("collision", "visual") if sets[k])
        chosen = sets["visual"] or sets["collision"]
        shape = shape_from_meshes(chosen, span_m, source=source)
        if len(chosen) < len(every):  # the hull and widths of every geom
            shape = replace(shape, points_m=shape_from_meshes(every, span_m).points_m)
        out[name] = replace(shape, notes=tuple(body_notes) + shape.notes)
    return out


# --- the whole ---------------------------------------------------------------------------


def mjcf_links(path: str | os.PathLike) -> MjcfLinks:
    """Every body's mass, inertia and shape of an MJCF, as written and as MuJoCo compiles it.

    Args:
        path: the MJCF (read with :func:`bgcrane.io.xmlfile.parse_xml_safely` before MuJoCo sees
            it).

    Returns:
        The bodies' masses and shapes, with notes and what MuJoCo did (:class:`MjcfLinks`).

    Raises:
        ModelFileError: the file fails :func:`bgcrane.io.xmlfile.parse_xml_safely` (then MuJoCo is
            not asked), or an inertial's number is not a number.
    """

    path = Path(path)
    root, _ = parse_xml_safely(path, kind="MJCF")
    comp = _compiler(root)
    bodies = _file_bodies(path, root, comp)
    notes: list[str] = []
    model, error, warning = _compile(path)
    frames = model  # the model whose body frames are the file's
    if model is not None and _wants_alignment(path):
        try:
            frames = _spec_compile(path, valid_inertia=False)
            notes.append(
                "MuJoCo aligns free bodies with their inertial frames here (alignfree): compiled "
                "values and geoms are taken from a compile with alignment off, in the file's "
                "frames"
            )
        except ValueError as exc:
            notes.append(
                "MuJoCo aligns free bodies with their inertial frames here (alignfree) and "
                f"cannot compile the file without ({_one_line(exc)}): a free body's "
                "compiled values and geoms are in its inertial frame"
            )
    geometry = frames
    if model is None:
        try:
            geometry = _spec_compile(path, valid_inertia=True)
            notes.append(
                "MuJoCo refused the file: the shapes come from a copy compiled with every "
                "inertia replaced by a valid one (geoms, meshes and frames unchanged)"
            )
        except ValueError as exc:
            geometry = None
            notes.append(f"no shapes: MuJoCo cannot compile even the geometry ({_one_line(exc)})")

    version = f"mujoco {mujoco.__version__}"
    pairs = _pair(bodies, frames) if frames is not None else {}
    compiled: dict[str, LinkMass] = {}
    for i, bid in pairs.items():
        compiled[bodies[i].name] = _compiled_mass(
            frames, bid, bodies[i].name, f"body '{bodies[i].name}' / compiled (MuJoCo)"
        )

    masses: list[LinkMass] = []
    from_geoms, overridden, massless, unknown, differ = [], [], [], [], []
    for body in bodies:
        mine = compiled.get(body.name)
        use_geoms = comp.inertiafromgeom == "true" or (
            body.inertial is None and comp.inertiafromgeom == "auto"
        )
        if use_geoms and mine is not None:
            if mine.mass_kg == 0 and not np.any(mine.inertia_com):
                massless.append(body.name)
                continue
            masses.append(replace(mine, where=f"body '{body.name}' / geoms (MuJoCo)"))
            from_geoms.append(body.name)
            if body.inertial is not None:
                overridden.append(body.name)
        elif body.inertial is not None:
            masses.append(body.inertial)
            if use_geoms:
                unknown.append(body.name)
            elif mine is not None and _differs(body.inertial, mine):
                differ.append((body.inertial, mine))
        elif use_geoms:
            unknown.append(body.name)
        else:
            massless.append(body.name)

    if from_geoms:
        notes.append(
            f"{_quoted(from_geoms)}: MuJoCo computed the mass and inertia from the geoms "
            f'(inertiafromgeom="{comp.inertiafromgeom}"): realizable and plausible by '
            "construction; the check can only see the geoms' densities or masses"
        )
    if overridden:
        notes.append(
            f'{_quoted(overridden)}: the file\'s <inertial> is overridden (inertiafromgeom="true")'
        )
    if unknown:
        notes.append(
            f"{_quoted(unknown)}: MuJoCo computes the inertia from the geoms, but it did not "
            "compile the file: the file's <inertial> is judged where it has one, no mass otherwise"
        )
    if massless:
        notes.append(
            f"{_quoted(massless)}: no mass (no <inertial> that MuJoCo uses, none from geoms): "
            "not judged"
        )
    if frames is not None:
        lost = [b.name for i, b in enumerate(bodies) if i not in pairs]
        if lost:
            notes.append(f"{_quoted(lost)}: not found by name in MuJoCo's model (not compared)")

    if model is None:
        engine = f"{version} refused the file: {error}"
    else:
        engine = f"{version} compiled the file"
        if warning:
            engine += f", with a warning: {warning}"
        if differ:
            causes = ", ".join(f'{k}="{v}"' for k, v in comp.set.items())
            parts = [
                f"'{a.name}' (file {a.mass_kg:.6g} kg, moments {_moments(a)} kg m^2; compiled "
                f"{b.mass_kg:.6g} kg, {_moments(b)} kg m^2)"
                for a, b in differ
            ]
            engine += (
                "; its compiled inertia differs from the file's for "
                + "; ".join(parts)
                + (f" (the compiler's {causes})" if causes else "")
            )
        else:
            engine += f"; the compiled inertia equals the file's (to {COMPILED_REL_TOL:g})"
        if from_geoms:
            engine += f"; computed from the geoms for {_quoted(from_geoms)}"

    shapes: dict[str, LinkShape] = {}
    if geometry is not None:
        gpairs = pairs if geometry is frames else _pair(bodies, geometry)
        shapes = _shapes(geometry, {bid: bodies[i].name for i, bid in gpairs.items()}, notes)
    return MjcfLinks(masses, shapes, notes, engine, compiled)
