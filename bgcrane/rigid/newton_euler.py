"""Newton-Euler of a serial chain in link frames, in scalar arithmetic.

One source for three evaluators: Python floats (one state), numpy arrays (elementwise over a
batch) and the tracers of :mod:`bgcrane.numerics.codegen` (the compiled rollouts' kernels). It only
adds and multiplies; the joint angles arrive as their (cos, sin), so the caller chooses how
to get them (``math``, numpy, or the tracer's hooks). The chain's numbers (joint origins and
axes, masses, centres of mass, inertias) are read once from the URDF chain
(:func:`link_constants`) and enter as Python floats: the code generator folds their
structural zeros and ones away.

The recursion (Featherstone's RNEA in link coordinates, motion vectors (ω, v), force vectors
(n, f), both at the link frame's origin):

* link i's frame is its joint frame (origin p₀, axes R₀ in the parent's frame) turned by
  Rot(a, θ) (revolute, about the unit axis a) or shifted by a q (prismatic); Q = R₀ Rot is
  its orientation in the parent's frame and p its origin there;
* V_i = (Qᵀ ω, Qᵀ (v + ω × p)) + S_i q̇_i, A_i = X_i A_{i−1} + V_i × S_i q̇_i + S_i q̈_i,
  with S_i = (a, 0) (revolute) or (0, a) (prismatic);
* F_i = I_i A_i + V_i ×* I_i V_i, with I V = (I_c ω + c × f, f), f = m (v + ω × c);
* backwards, F_{i−1} += (Q n + p × Q f, Q f), and τ_i = S_iᵀ F_i.

The root moves as the base: angular velocity ω₀ and acceleration α₀, and the classical
acceleration of its origin minus gravity, all in root axes. The root's linear velocity does
not enter (Galilean invariance: the frame's origin velocity changes no relative motion), so
it starts at zero, with the origin's classical acceleration as the spatial one. With the
base at rest, ω₀ = α₀ = 0 and the acceleration −Rᵀg, it is C q̇ + g (+ M q̈).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "LinkConstants",
    "bias",
    "configuration_rate",
    "floating_inverse_dynamics",
    "floating_parents",
    "link_constants",
    "link_frames",
    "quaternion_rotation",
    "root_link",
    "root_terms",
    "unit_quaternion",
]


@dataclass(frozen=True)
class LinkConstants:
    """One link of a chain, as Python floats (row-major tuples).

    Attributes:
        rotation: R₀, the joint frame's axes in the parent link's frame, 3 rows of 3.
        offset_m: p₀, the joint frame's origin in the parent link's frame [m], 3 floats.
        axis: the unit joint axis in the joint frame, 3 floats.
        revolute: revolute (or continuous) joint, else prismatic.
        mass_kg: the link's mass [kg].
        com_m: its centre of mass in the link frame [m], 3 floats.
        inertia_com: its rotational inertia about the centre of mass in link axes [kg m²],
            3 rows of 3.
    """

    rotation: tuple
    offset_m: tuple
    axis: tuple
    revolute: bool
    mass_kg: float
    com_m: tuple
    inertia_com: tuple


def link_constants(chain) -> tuple[LinkConstants, ...]:
    """The links of a :class:`bgcrane.io.chain.Chain`, from its joints and bodies (base first)."""
    out = []
    for joint, body in zip(chain.joints, chain.bodies, strict=True):
        r0 = joint.origin[:3, :3]
        out.append(
            LinkConstants(
                rotation=tuple(tuple(float(x) for x in row) for row in r0),
                offset_m=tuple(float(x) for x in joint.origin[:3, 3]),
                axis=tuple(float(x) for x in joint.axis),
                revolute=bool(joint.is_revolute),
                mass_kg=float(body.mass_kg),
                com_m=tuple(float(x) for x in body.com_m),
                inertia_com=tuple(tuple(float(x) for x in row) for row in body.inertia_com),
            )
        )
    return tuple(out)


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _scale(a, k):
    return (a[0] * k, a[1] * k, a[2] * k)


def _mat_vec(m, x):
    (a, b, c), (d, e, f), (g, h, i) = m
    x0, x1, x2 = x
    return (a * x0 + b * x1 + c * x2, d * x0 + e * x1 + f * x2, g * x0 + h * x1 + i * x2)


def _mat_t_vec(m, x):
    (a, b, c), (d, e, f), (g, h, i) = m
    x0, x1, x2 = x
    return (a * x0 + d * x1 + g * x2, b * x0 + e * x1 + h * x2, c * x0 + f * x1 + i * x2)


def _joint_rotation(link: LinkConstants, c, s):
    """Q = R₀ Rot(a, θ), Rot = c I + s [a]× + (1 − c) a aᵀ, from c = cos θ, s = sin θ (the
    diagonal entry of an axis ±e_i written as the exact 1 it is, not c + (1 − c))."""
    ax, ay, az = link.axis
    k = 1.0 - c

    def diagonal(a):  # about a unit axis ±e_i, Rot_ii = c + (1 − c) = 1 exactly
        return 1.0 if abs(a) == 1.0 else c + k * a * a

    rot = (
        (diagonal(ax), k * ax * ay - s * az, k * ax * az + s * ay),
        (k * ay * ax + s * az, diagonal(ay), k * ay * az - s * ax),
        (k * az * ax - s * ay, k * az * ay + s * ax, diagonal(az)),
    )
    r0 = link.rotation
    cols = [(rot[0][j], rot[1][j], rot[2][j]) for j in range(3)]
    prod = [_mat_vec(r0, col) for col in cols]  # the columns of R₀ Rot
    return tuple((prod[0][i], prod[1][i], prod[2][i]) for i in range(3))


def _inertia_times(link: LinkConstants, w, lin):
    """The spatial inertia times a motion vector (ω, v): (I_c ω + c × f, f), f = m (v + ω × c)."""
    c = link.com_m
    f = _scale(_add(lin, _cross(w, c)), link.mass_kg)
    n = _add(_mat_vec(link.inertia_com, w), _cross(c, f))
    return n, f


def bias(links, joints, qd, omega0, alpha0, accel0, qdd=None, parents=None) -> list:
    """The joint efforts of Newton-Euler on a moving root: M q̈ + b(q, q̇, base) [N m or N].

    Args:
        links: :func:`link_constants` of the chain, length n.
        joints: per joint, (cos θ, sin θ) for a revolute joint, q [m] for a prismatic one.
        qd: joint rates [rad/s or m/s], length n.
        omega0: the root's angular velocity in root axes [rad/s], 3 values.
        alpha0: its angular acceleration in root axes [rad/s²], 3 values.
        accel0: the classical acceleration of the root's origin minus gravity, in root axes
            [m/s²], 3 values (−Rᵀg on a base at rest).
        qdd: joint accelerations [rad/s² or m/s²], length n, or None for zero (the bias b).
        parents: ``parents[i]`` the link joint i moves relative to (−1: the root), as
            :attr:`bgcrane.io.chain.Chain.parents` (a kinematic tree); None: a serial chain.

    Each value is a float, an array (elementwise) or a tracer.

    Returns:
        the n efforts (a list), τ = M q̈ + b.
    """
    return _recursion(
        links, joints, qd, omega0, (0.0, 0.0, 0.0), alpha0, accel0, qdd, parents=parents
    )[0]


def root_terms(links, joints, qd, qdd, omega0, v0, alpha0, accel0) -> dict:
    """Newton-Euler with the root's full twist, for energies and the root's power.

    Args:
        links, joints, qd, qdd: as :func:`bias` (qdd required).
        omega0, v0: the root's angular velocity and its origin's velocity, root axes.
        alpha0: its angular acceleration, root axes.
        accel0: the root's spatial acceleration's linear part minus gravity, root axes:
            Rᵀp̈ − ω₀ × v₀ − Rᵀg (:meth:`bgcrane.BaseState.in_root_frame`'s V̇₀ less gravity).

    Returns:
        dict: ``tau`` (n), ``force`` and ``moment`` (3 each): Σ F_l, the wrench the root and
        any external force apply to the chain, at the root origin in root axes (gravity
        included); ``kinetic`` ½ Σ V_lᵀ I_l V_l [J]; ``com`` the centres of mass in root
        coordinates (n × 3) [m].
    """
    tau, root, kinetic, com = _recursion(
        links, joints, qd, omega0, v0, alpha0, accel0, qdd, energy=True
    )
    return {"tau": tau, "moment": root[0], "force": root[1], "kinetic": kinetic, "com": com}


def _serial(n: int) -> tuple[int, ...]:
    return tuple(range(-1, n - 1))


def link_frames(links, joints) -> list:
    """Each link's frame in its parent link's frame: (Q, p), Q = R₀ Rot(a, θ) (3 rows of 3)
    and p [m] (3 values); ``joints`` as in :func:`bias`."""
    frames = []
    for i, link in enumerate(links):
        if link.revolute:
            c, s = joints[i]
            frames.append((_joint_rotation(link, c, s), link.offset_m))
        else:
            rot = link.rotation
            frames.append((rot, _add(link.offset_m, _scale(_mat_vec(rot, link.axis), joints[i]))))
    return frames


def _recursion(
    links, joints, qd, omega0, v0, alpha0, accel0, qdd, energy=False, parents=None, wrench=False
):
    """(τ, root wrench (n, f), kinetic energy, centres of mass in root coordinates); the
    root wrench is summed with ``energy`` or ``wrench``."""
    parents = _serial(len(links)) if parents is None else tuple(parents)
    root = (tuple(omega0), tuple(v0), tuple(alpha0), tuple(accel0))
    motion = []  # per link: (ω, v, α, a) in link axes
    frames = link_frames(links, joints)
    forces, kinetic, com = [], 0.0, []
    poses = []
    identity = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    for i, link in enumerate(links):
        rot, p = frames[i]
        w, lin, al, acc = root if parents[i] < 0 else motion[parents[i]]
        # Motion vectors to the link: (Qᵀ ω, Qᵀ (v + ω × p)), then the joint's S q̇.
        w_new = _mat_t_vec(rot, w)
        lin_new = _mat_t_vec(rot, _add(lin, _cross(w, p)))
        al_new = _mat_t_vec(rot, al)
        acc_new = _mat_t_vec(rot, _add(acc, _cross(al, p)))
        sqd = _scale(link.axis, qd[i])
        if link.revolute:
            w_new = _add(w_new, sqd)
            # V × S q̇ = (ω × a q̇, v × a q̇)
            al_new = _add(al_new, _cross(w_new, sqd))
            acc_new = _add(acc_new, _cross(lin_new, sqd))
            if qdd is not None:
                al_new = _add(al_new, _scale(link.axis, qdd[i]))
        else:
            lin_new = _add(lin_new, sqd)
            acc_new = _add(acc_new, _cross(w_new, sqd))  # V × S q̇ = (0, ω × a q̇)
            if qdd is not None:
                acc_new = _add(acc_new, _scale(link.axis, qdd[i]))
        w, lin, al, acc = w_new, lin_new, al_new, acc_new
        motion.append((w, lin, al, acc))
        n_a, f_a = _inertia_times(link, al, acc)
        n_v, f_v = _inertia_times(link, w, lin)
        # F = I A + V ×* I V, V ×* (n, f) = (ω × n + v × f, ω × f)
        n = _add(n_a, _add(_cross(w, n_v), _cross(lin, f_v)))
        f = _add(f_a, _cross(w, f_v))
        forces.append([n, f])
        if energy:  # ½ Vᵀ I V, and the link's pose in the root frame
            kinetic = kinetic + 0.5 * (_dot(w, n_v) + _dot(lin, f_v))
            pose_rot, pose_pos = (
                (identity, (0.0, 0.0, 0.0)) if parents[i] < 0 else poses[parents[i]]
            )
            pose_pos = _add(pose_pos, _mat_vec(pose_rot, p))
            pose_rot = _mat_mat(pose_rot, rot)
            poses.append((pose_rot, pose_pos))
            com.append(_add(pose_pos, _mat_vec(pose_rot, link.com_m)))
    tau = [None] * len(links)
    root_wrench = [(0.0, 0.0, 0.0), (0.0, 0.0, 0.0)]
    for i in range(len(links) - 1, -1, -1):
        n, f = forces[i]
        link = links[i]
        a = link.axis
        vec = n if link.revolute else f
        tau[i] = vec[0] * a[0] + vec[1] * a[1] + vec[2] * a[2]
        if parents[i] < 0 and not (energy or wrench):
            continue
        n_parent, f_parent = _force_to_parent(frames[i], n, f)
        target = forces[parents[i]] if parents[i] >= 0 else root_wrench
        target[0] = _add(target[0], n_parent)
        target[1] = _add(target[1], f_parent)
    return tau, root_wrench, kinetic, com


def _force_to_parent(frame, n, f):
    """A force vector (n, f) at a link's origin in its axes, at its parent's (Q n + p × Q f,
    Q f)."""
    rot, p = frame
    f_parent = _mat_vec(rot, f)
    return _add(_mat_vec(rot, n), _cross(p, f_parent)), f_parent


def root_link(body) -> LinkConstants:
    """A floating tree's root body (a :class:`bgcrane.io.chain.Body`: mass, centre of mass and
    inertia in the root frame) as link constants (no joint: identity frame, no axis)."""
    return LinkConstants(
        rotation=((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
        offset_m=(0.0, 0.0, 0.0),
        axis=(0.0, 0.0, 0.0),
        revolute=True,
        mass_kg=float(body.mass_kg),
        com_m=tuple(float(x) for x in body.com_m),
        inertia_com=tuple(tuple(float(x) for x in row) for row in body.inertia_com),
    )


def quaternion_rotation(x, y, z, w):
    """The rotation matrix of a unit quaternion (x, y, z, w), 3 rows of 3 (the one source of
    :func:`bgcrane.rigid.floating.quaternion_to_rotation` and the floating-base kernels)."""
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
        (2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
        (2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)),
    )


def unit_quaternion(x, y, z, w, sqrt):
    """The quaternion (x, y, z, w) divided by its norm √(x² + y² + z² + w²) (the sum in that
    order), 4 values; ``sqrt`` the square root of the caller's evaluator (``math.sqrt``,
    ``np.sqrt``, the tracer's hook)."""
    norm = sqrt(((x * x + y * y) + z * z) + w * w)
    return [x / norm, y / norm, z / norm, w / norm]


def configuration_rate(q, v) -> list:
    """dq/dt of a free-flyer tree (Pinocchio's coordinates, :mod:`bgcrane.rigid.floating`): the
    root origin's R v (v in root axes, R the root quaternion's rotation), the quaternion's
    ½ q ⊗ (ω, 0) (ω in root axes), then the joint rates.

    Args:
        q: nq = n + 7 values: position [m], unit quaternion (x, y, z, w), joints.
        v: nv = n + 6 values: the root origin's velocity and angular velocity in root axes
            [m/s, rad/s], then the joint rates.

    Returns:
        nq values [m/s, 1/s, rad/s or m/s].
    """
    x, y, z, w = q[3], q[4], q[5], q[6]
    lin = _mat_vec(quaternion_rotation(x, y, z, w), (v[0], v[1], v[2]))
    om = (v[3], v[4], v[5])
    vec = _add(_scale(om, w), _cross((x, y, z), om))  # w ω + q_v × ω
    return [*lin, *_scale(vec, 0.5), -0.5 * _dot((x, y, z), om), *v[6:]]


def floating_parents(parents) -> tuple[int, ...]:
    """The parent of each velocity coordinate of a free-flyer tree, for
    :func:`bgcrane.rigid.joint_space.solve_mass_matrix`: the root's six as a chain, then each
    joint below the root's last (its parent joint's otherwise)."""
    return (-1, 0, 1, 2, 3, 4, *(5 if p < 0 else 6 + p for p in parents))


def floating_inverse_dynamics(root, links, joints, rotation, v, a, gravity, parents) -> list:
    """Newton-Euler of a tree on a free-flyer root, in Pinocchio's conventions
    (:mod:`bgcrane.rigid.floating`): the nv = n + 6 generalized efforts, the root's wrench
    (force; moment about the root origin, root axes) first.

    Args:
        root: :func:`root_link` of the root body.
        links, joints, parents: as :func:`bias`.
        rotation: the root's orientation in the world, 3 rows of 3.
        v: nv velocities (the root origin's velocity and the angular velocity in root axes,
            then the joint rates).
        a: nv accelerations (the root's spatial acceleration in root axes, then q̈), or None
            for zero (the bias C v + g).
        gravity: the world's gravity [m/s²], 3 values, or None (no gravity: C v).
    """
    lin, w = tuple(v[0:3]), tuple(v[3:6])
    acc, al = ((0.0, 0.0, 0.0),) * 2 if a is None else (tuple(a[0:3]), tuple(a[3:6]))
    if gravity is not None:  # the root accelerating by −Rᵀg in root axes
        acc = _add(acc, _scale(_mat_t_vec(rotation, gravity), -1.0))
    qd, qdd = list(v[6:]), None if a is None else list(a[6:])
    tau, root_wrench, _, _ = _recursion(
        links, joints, qd, w, lin, al, acc, qdd, parents=parents, wrench=True
    )
    n_a, f_a = _inertia_times(root, al, acc)
    n_v, f_v = _inertia_times(root, w, lin)
    moment = _add(root_wrench[0], _add(n_a, _add(_cross(w, n_v), _cross(lin, f_v))))
    force = _add(root_wrench[1], _add(f_a, _cross(w, f_v)))
    return [*force, *moment, *tau]


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _mat_mat(a, b):
    cols = [_mat_vec(a, (b[0][j], b[1][j], b[2][j])) for j in range(3)]
    return tuple((cols[0][i], cols[1][i], cols[2][i]) for i in range(3))
