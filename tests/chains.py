"""A generator of random serial-chain and kinematic-tree URDFs for the cross-checks (seeded, so
failures repeat)."""

from __future__ import annotations

import numpy as np

__all__ = ["random_chain_urdf", "random_inertia"]


def _f(x: float) -> str:
    return f"{x:.17g}"


def _vec(v) -> str:
    return " ".join(_f(x) for x in v)


def random_inertia(rng: np.random.Generator, mass: float) -> np.ndarray:
    """A full (non-diagonal) inertia tensor of a real body [kg m^2], shape (3, 3).

    Principal moments a = y + z, b = x + z, c = x + y from positive second moments x, y, z
    always satisfy the triangle inequality; a random rotation makes the tensor non-diagonal.
    """
    x, y, z = mass * rng.uniform(0.002, 0.08, 3)
    d = np.diag([y + z, x + z, x + y])
    a = rng.normal(size=(3, 3))
    r, _ = np.linalg.qr(a)
    return r @ d @ r.T


def _inertial(rng, mass: float) -> str:
    i = random_inertia(rng, mass)
    com = rng.uniform(-0.3, 0.3, 3)
    rpy = rng.uniform(-np.pi, np.pi, 3)
    return (
        f'<inertial><origin xyz="{_vec(com)}" rpy="{_vec(rpy)}"/>'
        f'<mass value="{_f(mass)}"/>'
        f'<inertia ixx="{_f(i[0, 0])}" ixy="{_f(i[0, 1])}" ixz="{_f(i[0, 2])}" '
        f'iyy="{_f(i[1, 1])}" iyz="{_f(i[1, 2])}" izz="{_f(i[2, 2])}"/></inertial>'
    )


def _axis(rng) -> np.ndarray:
    if rng.random() < 0.3:  # an axis along x, y or z, signed (Pinocchio's aligned joints)
        a = np.zeros(3)
        a[rng.integers(3)] = rng.choice([-1.0, 1.0])
        return a
    a = rng.normal(size=3)
    return a / np.linalg.norm(a)


def random_chain_urdf(rng: np.random.Generator, dof: int, *, tree: bool = False) -> tuple[str, str]:
    """A random fixed-base serial chain (or, with ``tree``, a kinematic tree) as URDF text.

    Revolute, continuous and prismatic joints with random axes and origins; random COM
    offsets and full inertia tensors; fixed links in between (some massless, some with mass);
    a fixed sensor branch off a middle link; a tip frame at the end.

    Args:
        rng: the random generator.
        dof: number of moving joints (1 to 9).
        tree: each moving joint hangs from a link drawn from the base and every link so far
            (branches, also through fixed links), not from the last one.

    Returns:
        (URDF text, name of the tip frame).
    """
    parts = ['<?xml version="1.0"?>', '<robot name="random_chain">', '<link name="base"/>']
    parent = "base"
    so_far = ["base"]
    for i in range(dof):
        if tree:
            parent = so_far[rng.integers(len(so_far))]
        if rng.random() < 0.4:  # a fixed link in between, massive or massless
            name = f"spacer{i}"
            body = _inertial(rng, rng.uniform(0.1, 2.0)) if rng.random() < 0.5 else ""
            parts.append(f'<link name="{name}">{body}</link>')
            parts.append(
                f'<joint name="fix{i}" type="fixed"><parent link="{parent}"/>'
                f'<child link="{name}"/><origin xyz="{_vec(rng.uniform(-0.3, 0.3, 3))}" '
                f'rpy="{_vec(rng.uniform(-np.pi, np.pi, 3))}"/></joint>'
            )
            parent = name
            so_far.append(name)
        jtype = rng.choice(["revolute", "continuous", "prismatic"], p=[0.5, 0.25, 0.25])
        link = f"link{i}"
        parts.append(f'<link name="{link}">{_inertial(rng, rng.uniform(0.3, 5.0))}</link>')
        limit = (
            '<limit lower="-3" upper="3" effort="100" velocity="10"/>'
            if jtype != "continuous"
            else '<limit effort="100" velocity="10"/>'
        )
        parts.append(
            f'<joint name="j{i}" type="{jtype}"><parent link="{parent}"/><child link="{link}"/>'
            f'<origin xyz="{_vec(rng.uniform(-0.6, 0.6, 3))}" '
            f'rpy="{_vec(rng.uniform(-np.pi, np.pi, 3))}"/>'
            f'<axis xyz="{_vec(_axis(rng))}"/>{limit}</joint>'
        )
        if i == dof // 2:  # a fixed branch: a sensor frame with a little mass
            parts.append(f'<link name="sensor{i}">{_inertial(rng, 0.05)}</link>')
            parts.append(
                f'<joint name="sensor_joint{i}" type="fixed"><parent link="{link}"/>'
                f'<child link="sensor{i}"/><origin xyz="{_vec(rng.uniform(-0.2, 0.2, 3))}"/>'
                "</joint>"
            )
        parent = link
        so_far.append(link)
    parts.append('<link name="tool"/>')
    parts.append(
        f'<joint name="tool_joint" type="fixed"><parent link="{parent}"/>'
        f'<child link="tool"/><origin xyz="{_vec(rng.uniform(-0.3, 0.3, 3))}" '
        f'rpy="{_vec(rng.uniform(-np.pi, np.pi, 3))}"/></joint>'
    )
    parts.append("</robot>")
    return "\n".join(parts), "tool"
