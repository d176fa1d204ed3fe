"""The URDF loader: what it accepts (fixed branches, massless frames, missing meshes) and what
it refuses with a BgcraneError naming the element."""

from __future__ import annotations

import numpy as np
import pytest

import bgcrane
from bgcrane.errors import BgcraneError, ModelStructureError

LINK = (
    '<link name="{n}"><inertial><mass value="1"/>'
    '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>'
)


def joint(name, parent, child, jtype="revolute", xyz="0 0 0.5"):
    """A joint element with an axis along y."""
    return (
        f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/>'
        f'<child link="{child}"/><origin xyz="{xyz}"/><axis xyz="0 1 0"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
    )


def write(tmp_path, body, name="m.urdf"):
    """Write a robot with the given body."""
    p = tmp_path / name
    p.write_text(f'<?xml version="1.0"?><robot name="r"><link name="base"/>{body}</robot>')
    return p


def test_fixed_branches_and_massless_frames_load(tmp_path):
    """Fixed-only branches merge into their parent; a link without <inertial> is massless."""
    body = (
        LINK.format(n="a")
        + joint("j1", "base", "a")
        + '<link name="frame_only"/>'
        + joint("f1", "a", "frame_only", "fixed")
        + LINK.format(n="sensor")
        + joint("f2", "a", "sensor", "fixed", xyz="0.2 0 0")
        + LINK.format(n="b")
        + joint("j2", "a", "b")
    )
    m = bgcrane.load(write(tmp_path, body))
    assert m.joint_names == ("j1", "j2")
    assert m.chain.bodies[0].mass_kg == 2.0  # a + sensor
    assert set(m.chain.bodies[0].links) == {"a", "frame_only", "sensor"}
    # merged COM: a at the origin, sensor at x = 0.2 m, equal masses
    np.testing.assert_allclose(m.chain.bodies[0].com_m, [0.1, 0, 0], atol=1e-15)


def test_missing_meshes_do_not_matter(tmp_path):
    """A URDF whose mesh files do not exist still loads: meshes are irrelevant to dynamics."""
    body = (
        '<link name="a"><visual><geometry><mesh filename="package://nowhere/a.stl"/>'
        '</geometry></visual><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" '
        'ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>' + joint("j1", "base", "a")
    )
    assert bgcrane.load(write(tmp_path, body)).dof == 1


@pytest.mark.parametrize(
    ("body", "fragment"),
    [
        (
            LINK.format(n="a")
            + LINK.format(n="b")
            + joint("j1", "base", "a")
            + joint("j2", "a", "b").replace("</joint>", '<mimic joint="nowhere"/></joint>'),
            "joint 'j2' / mimic",
        ),
        (LINK.format(n="a") + LINK.format(n="b") + joint("j1", "base", "a"), "several roots"),
        (
            LINK.format(n="a")
            + LINK.format(n="b")
            + joint("j1", "base", "a")
            + joint("j2", "a", "b")
            + joint("j3", "b", "a"),
            "joint 'j3'",
        ),
        (LINK.format(n="a") + joint("j1", "base", "a", "floating"), "joint 'j1'"),
        (LINK.format(n="a") + joint("j1", "base", "a", "planar"), "joint 'j1'"),
    ],
    ids=["mimic_of_nothing", "two_roots", "loop", "floating", "planar"],
)
def test_unsupported_structures_name_the_element(tmp_path, body, fragment):
    """A mimic of a joint that does not exist, two roots, a loop, a floating or planar joint
    below the root: ModelStructureError naming it."""
    with pytest.raises(ModelStructureError) as info:
        bgcrane.load(write(tmp_path, body))
    assert fragment in str(info.value)
    assert "m.urdf" in str(info.value)


def test_a_tree_loads_depth_first_with_its_parents(tmp_path):
    """Two branches from one body (a gripper's fingers): joints depth first in the file's
    order, each with the body it moves relative to; a mimic is recorded, not applied."""
    body = (
        LINK.format(n="a") + LINK.format(n="b") + LINK.format(n="c") + LINK.format(n="d")
        + joint("j1", "base", "a") + joint("j2", "a", "b") + joint("j4", "b", "d")
        + joint("j3", "a", "c").replace(
            "</joint>", '<mimic joint="j2" multiplier="-1" offset="0.1"/></joint>'
        )
    )  # fmt: skip
    m = bgcrane.load(write(tmp_path, body))
    assert m.joint_names == ("j1", "j2", "j4", "j3")
    assert m.chain.parents == (-1, 0, 1, 0) and not m.chain.is_serial
    assert m.chain.joints[3].mimic == ("j2", -1.0, 0.1)
    assert m.chain.joints[1].mimic is None


def test_massless_moving_link_is_refused(tmp_path):
    """A moving link with nothing massive after it leaves M singular: refused at load."""
    body = '<link name="a"/>' + joint("j1", "base", "a")
    with pytest.raises(BgcraneError, match="singular"):
        bgcrane.load(write(tmp_path, body))


def test_unknown_name_is_refused():
    """A name that is neither a shipped model nor a file says what is accepted."""
    with pytest.raises(BgcraneError, match="not found"):
        bgcrane.load("no_such_model")


@pytest.mark.parametrize("jtype", ["revolute", "prismatic"])
def test_limited_joint_without_limit_is_refused(tmp_path, jtype):
    """A revolute or prismatic joint without <limit effort velocity> is not valid URDF (and
    Pinocchio refuses it): a ModelFileError naming the joint, not a one-sided comparison."""
    body = (
        LINK.format(n="a") + f'<joint name="j1" type="{jtype}"><parent link="base"/>'
        '<child link="a"/><axis xyz="0 1 0"/></joint>'
    )
    with pytest.raises(bgcrane.ModelFileError, match="joint 'j1' / limit"):
        bgcrane.load(write(tmp_path, body))
