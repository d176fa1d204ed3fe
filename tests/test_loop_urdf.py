"""A URDF tree closed by a closures TOML (bgcrane.io.mjcf.load_urdf_with_closures) is the same
mechanism as the MJCF that writes the same bodies with a connect: two files, two readers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bgcrane.errors import ModelFileError
from bgcrane.io.mjcf import load_urdf_with_closures
from bgcrane.rigid.loops import LoopModel
from tests.loop_models import four_bar_points, four_bar_xml


def _angle(p, q):
    return math.atan2(-(q - p)[2], (q - p)[0])


def _link(name, mass, length, radius=0.05):
    axial, transverse = mass * radius**2 / 2, mass * length**2 / 12
    return (
        f'<link name="{name}"><inertial><origin xyz="{length / 2!r} 0 0"/>'
        f'<mass value="{mass}"/><inertia ixx="{axial!r}" iyy="{transverse!r}" '
        f'izz="{transverse!r}" ixy="0" ixz="0" iyz="0"/></inertial></link>'
    )


def _four_bar_urdf(a=1.0, b=2.5, c=2.0, d=2.0, masses=(1.0, 2.0, 1.5)) -> str:
    o, a_pt, b_pt, c_pt = four_bar_points(a, b, c, d)
    p1, p2, p3 = _angle(o, a_pt), _angle(a_pt, b_pt), _angle(c_pt, b_pt)

    def joint(name, parent, child, xyz, pitch):
        return (
            f'<joint name="{name}" type="continuous"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}" rpy="0 {pitch!r} 0"/>'
            '<axis xyz="0 1 0"/></joint>'
        )

    return (
        '<robot name="four_bar"><link name="ground"/>'
        + _link("crank", masses[0], a) + _link("coupler", masses[1], b)
        + _link("rocker", masses[2], c)
        + joint("j1", "ground", "crank", "0 0 0", p1)
        + joint("j2", "crank", "coupler", f"{a} 0 0", p2 - p1)
        + joint("j3", "ground", "rocker", f"{d} 0 0", p3)
        + "</robot>"
    )  # fmt: skip


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    folder = tmp_path_factory.mktemp("loop_urdf")
    (folder / "four_bar.urdf").write_text(_four_bar_urdf(), encoding="utf-8")
    (folder / "loops.toml").write_text(
        '[[closure]]\nname = "close"\nkind = "point"\nlink1 = "coupler"\nlink2 = "rocker"\n'
        "anchor1_m = [2.5, 0, 0]\n",
        encoding="utf-8",
    )
    (folder / "four_bar.xml").write_text(four_bar_xml(), encoding="utf-8")
    urdf = LoopModel(load_urdf_with_closures(folder / "four_bar.urdf", folder / "loops.toml"))
    mjcf = LoopModel.from_mjcf(folder / "four_bar.xml")
    return urdf, mjcf, folder


def test_the_urdf_and_the_mjcf_are_one_mechanism(both):
    """The same closure anchors, and the same q̈ and Gᵀλ at the MJCF's random consistent
    states: round-off of two readers composing the same numbers (measured ~1e-15)."""
    urdf, mjcf, _ = both
    assert urdf.joint_names == mjcf.joint_names == ("j1", "j2", "j3")
    assert np.max(np.abs(urdf.residual(np.zeros(3)))) < 1e-14
    rng = np.random.default_rng(7)
    qs, vs = mjcf.random_consistent_states(rng, 5)
    for q, v in zip(qs, vs, strict=True):
        tau = rng.uniform(-10, 10, 3)
        a, b = urdf.dynamics(q, v, tau), mjcf.dynamics(q, v, tau)
        assert np.allclose(a.qdd, b.qdd, rtol=0, atol=1e-12 * np.abs(b.qdd).max())
        assert np.allclose(a.generalized_force, b.generalized_force, rtol=0,
                           atol=1e-12 * np.abs(b.generalized_force).max())  # fmt: skip


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ('[[closure]]\nkind = "hinge"\nlink1 = "coupler"\nlink2 = "rocker"\n', "kind"),
        ('[[closure]]\nkind = "point"\nlink1 = "coupler"\nlink2 = "nolink"\n', "no link"),
        ('[[closure]]\nkind = "point"\nlink1 = "coupler"\nlink2 = "rocker"\n'
         'anchor1_m = [1, "x", 0]\n', "anchor1_m"),
        ("title = 'no closures'\n", "[[closure]]"),
    ],
)  # fmt: skip
def test_a_bad_closures_file_is_refused_by_name(both, text, words):
    _, _, folder = both
    bad = folder / "bad.toml"
    bad.write_text(text, encoding="utf-8")
    with pytest.raises(ModelFileError, match=words.replace("[", r"\[")) as info:
        load_urdf_with_closures(folder / "four_bar.urdf", bad)
    assert str(bad) in str(info.value) and "\n" not in str(info.value)
