"""MuJoCo from the URDF alone: the model MuJoCo's own URDF import makes of the same file.

``validate --urdf FILE`` without ``--mjcf`` compares with MuJoCo all the same: it writes a
copy of the URDF that MuJoCo compiles (:func:`derive`) and runs the geometry comparison and the
rollouts on it, as with a hand-written MJCF. The copy differs from the URDF only where MuJoCo
would otherwise read more than the dynamics bgcrane models, and each change is listed in the
report (and in the JSON, ``mjcf_derived``):

* ``<visual>`` and ``<collision>`` dropped (their meshes are not needed, and not shipped);
* joint position limits dropped (the native model has none: MuJoCo's limit constraints would
  act where bgcrane's do not), and ``<dynamics>`` damping and friction (likewise);
* ``<mimic>`` dropped: MuJoCo's URDF import turns a mimic into a joint equality constraint
  (probed: mujoco 4.1.0 adds an ``mjEQ_JOINT`` with the multiplier as its linear
  coefficient), while bgcrane, like Pinocchio by default, keeps the joint independent;
* a MuJoCo ``<compiler>`` block: ``fusestatic="false"`` (bodies welded by fixed joints stay
  bodies, as in the URDF), ``discardvisual="true"``, ``inertiafromgeom="false"`` (the inertias
  are the URDF's, never derived from geometry).

What MuJoCo's import then makes of it is checked, not assumed: the geometry stage compares
every body's mass, centre of mass and inertia, every joint axis and anchor, and M(q) with the
URDF's, so a change the import makes (a massless link, a limit) shows as a difference.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import mujoco

import bgcrane
from bgcrane.errors import ModelFileError
from bgcrane.io.xmlfile import parse_xml_safely

__all__ = ["derive", "rollout_model"]


def _unused_name(root, stem: str) -> str:
    """``stem``, or ``stem_2``, ``stem_3``...: a link name the URDF does not use."""
    taken = {link.get("name") for link in root.iter("link")}
    name, k = stem, 2
    while name in taken:
        name, k = f"{stem}_{k}", k + 1
    return name


def derive(urdf: str | Path, out: str | Path, *, floating: bool = False) -> dict:
    """Write the MuJoCo-ready copy of ``urdf`` to ``out`` (a ``.urdf`` MuJoCo compiles).

    Args:
        urdf: the URDF (already read by :func:`bgcrane.load`, so it is safe to parse).
        out: the file to write.
        floating: put the root link on a free joint: a link ``world`` (MuJoCo's world body)
            and a URDF ``floating`` joint ``root_joint`` from it to the root link, which
            MuJoCo's import makes a free joint.

    Returns:
        dict: ``from`` (the URDF), ``file`` (``out``), ``mujoco`` (version), ``changes``
        (sentences, one per kind of change, with counts and names).

    Raises:
        ModelFileError: MuJoCo cannot compile the copy (its message, on one line).
    """
    from lxml import etree

    urdf, out = Path(urdf), Path(out)
    root, _ = parse_xml_safely(urdf)
    dropped_other = []
    for el in list(root):  # <gazebo>, <transmission>, ...: simulator plugins, not dynamics
        if isinstance(el.tag, str) and el.tag not in ("link", "joint", "material"):
            root.remove(el)
            dropped_other.append(el.tag)
    # MuJoCo's import numbers joints in the file's order; bgcrane (and Pinocchio) depth first
    # with siblings by name. Put the joints in bgcrane's order, so both number them alike.
    frames = list(bgcrane.load(urdf).chain.frames)
    joints = sorted(
        root.findall("joint"),
        key=lambda j: frames.index(j.find("child").get("link")),
    )
    for j in joints:
        root.remove(j)
    for j in joints:
        root.append(j)
    dropped_geometry = 0
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
                dropped_geometry += 1
    limits, dynamics, mimics = [], [], []
    for joint in root.iter("joint"):
        for lim in joint.findall("limit"):
            if "lower" in lim.attrib or "upper" in lim.attrib:
                lim.attrib.pop("lower", None)
                lim.attrib.pop("upper", None)
                limits.append(joint.get("name"))
        for dyn in joint.findall("dynamics"):
            joint.remove(dyn)
            dynamics.append(joint.get("name"))
        for mim in joint.findall("mimic"):
            joint.remove(mim)
            mimics.append(joint.get("name"))
    renamed_root = None
    if floating:
        base = bgcrane.load(urdf).chain.base_link
        if base == "world":
            # MuJoCo makes a link named 'world' its world body (welded): the copy renames it
            # so that it can fly; the comparison finds the root by its free joint, not by name.
            renamed_root = base = _unused_name(root, "world_root")
            for link in root.iter("link"):
                if link.get("name") == "world":
                    link.set("name", base)
            for el in root.iter("parent", "child"):
                if el.get("link") == "world":
                    el.set("link", base)
        root.insert(0, etree.Element("link", name="world"))
        free = etree.Element("joint", name="root_joint", type="floating")
        etree.SubElement(free, "parent", link="world")
        etree.SubElement(free, "child", link=base)
        root.insert(1, free)
    for old in root.findall("mujoco"):
        root.remove(old)
    block = etree.SubElement(root, "mujoco")
    etree.SubElement(
        block,
        "compiler",
        {"fusestatic": "false", "discardvisual": "true", "inertiafromgeom": "false"},
    )
    out.write_bytes(etree.tostring(root, xml_declaration=True, encoding="utf-8"))
    try:
        mujoco.MjSpec.from_file(str(out)).compile()
    except ValueError as exc:
        text = " ".join(str(exc).split())
        raise ModelFileError(urdf, f"MuJoCo's URDF import cannot compile it: {text}") from None

    def names(items):
        shown = ", ".join(f"'{n}'" for n in items[:4])
        return shown + (f" and {len(items) - 4} more" if len(items) > 4 else "")

    changes = [
        "compiled by MuJoCo's URDF import with fusestatic=false, discardvisual=true, "
        "inertiafromgeom=false (bodies as in the URDF, its inertias, no geometry)"
    ]
    if dropped_geometry:
        changes.append(f"{dropped_geometry} <visual>/<collision> elements dropped")
    if dropped_other:
        kinds = sorted(set(dropped_other))
        changes.append(
            f"{len(dropped_other)} other elements dropped ({', '.join(f'<{k}>' for k in kinds)})"
        )
    changes.append("joints listed in bgcrane's (Pinocchio's) depth-first order")
    if renamed_root:
        changes.append(
            f"the root link 'world' renamed '{renamed_root}' (MuJoCo's import welds a link "
            "named 'world' to its world body)"
        )
    if floating:
        changes.append(
            "a link 'world' and a floating joint 'root_joint' to the root link added: "
            "MuJoCo's free joint, the URDF's root flying free as Pinocchio's free flyer"
        )
    if limits:
        changes.append(
            f"position limits of {len(limits)} joints dropped ({names(limits)}): bgcrane "
            "models none, MuJoCo's limit constraints would act"
        )
    if dynamics:
        changes.append(
            f"<dynamics> damping/friction of {len(dynamics)} joints dropped ({names(dynamics)}): "
            "bgcrane models none"
        )
    if mimics:
        changes.append(
            f"<mimic> of {len(mimics)} joints dropped ({names(mimics)}): MuJoCo would couple "
            "them by an equality constraint; they are independent joints here, as in "
            "bgcrane and Pinocchio's default"
        )
    return {
        "from": str(urdf),
        "file": out.name,
        "mujoco": mujoco.__version__,
        "changes": changes,
    }


def rollout_model(model, dt: float, damping):
    """MuJoCo's import of a model's URDF (:func:`derive`), compiled and set up as the
    benchmark's and the tests' generic rollouts run it: RK4 at ``dt``, joint damping
    ``damping`` (n,), contacts and joint limits off, efforts through ``qfrc_applied``."""

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "model.urdf"
        derive(model.urdf_path, out)
        mj = mujoco.MjModel.from_xml_path(str(out))
    mj.opt.timestep = dt
    mj.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    mj.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    mj.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_LIMIT)
    mj.dof_damping[:] = damping
    return mj
