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
    "coriolis_matrix",
    "floating_inverse_dynamics",
    "floating_parents",
    "link_constants",
    "link_frames",
    "mass_matrix",
    "quaternion_rotation",
    "root_link",
    "root_terms",
    "solve_mass_matrix",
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


def _cross_gram(a, b):
    """[a]×ᵀ [b]× = (a · b) 1 − b aᵀ (3 rows of 3)."""
    d = _dot(a, b)
    return tuple(tuple((d if i == j else 0.0) - b[i] * a[j] for j in range(3)) for i in range(3))


def _mat_add(a, b):
    return tuple(tuple(a[i][j] + b[i][j] for j in range(3)) for i in range(3))


def _rotate_inertia(rot, inertia):
    """Q I Qᵀ (3 rows of 3)."""
    qi = _mat_mat(rot, inertia)
    return tuple(tuple(_dot(qi[i], rot[j]) for j in range(3)) for i in range(3))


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
    :func:`solve_mass_matrix`: the root's six as a chain, then each joint below the root's
    last (its parent joint's otherwise)."""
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


def mass_matrix(links, joints, parents=None, root=None) -> list:
    """The joint-space mass matrix M(q) by the composite-rigid-body algorithm, link frames.

    Each link's inertia about its frame's origin, as (m, h = m c, Ī = I_c + m [c]×ᵀ[c]×), is
    added into its parent's frame (Q, p): h' = Q h + m p, Ī' = Q Ī Qᵀ + m [p]×ᵀ[p]× +
    [p]×ᵀ[Qh]× + [Qh]×ᵀ[p]× (no division: a massless link is no special case); then
    F = Iᶜ_i S_i = (Ī ω + h × v, m v + ω × h), M_ii = S_iᵀ F, and F carried to each ancestor j
    gives M_ij = M_ji = S_jᵀ F. Entries of links on different branches stay 0.0 (a Python
    float: the code generator folds them away).

    With ``root`` (:func:`root_link`: a free-flyer root body) M is the floating tree's,
    nv = n + 6 rows, the root's six (linear, angular in root axes, Pinocchio's order) first:
    the root block is the whole tree's composite inertia at the root origin, [[m 1, −[h]×],
    [[h]×, Ī]], and joint i's column there its F carried up to the root.

    Args:
        links, joints, parents: as :func:`bias`.
        root: None (a fixed base) or the root body's :func:`root_link`.

    Returns:
        M as n (or n + 6) rows of as many values [kg m², kg m, kg].
    """
    n = len(links)
    parents = _serial(n) if parents is None else tuple(parents)
    frames = link_frames(links, joints)
    comp = _composites(
        [_link_inertia(link) for link in (links if root is None else (*links, root))],
        frames,
        parents,
        root is not None,
    )
    k = 0 if root is None else 6  # the joints' first row
    out = [[0.0] * (n + k) for _ in range(n + k)]
    for i, link in enumerate(links):
        nf, ff = _inertia_form_times(comp[i], *_motion_axis(link))
        out[k + i][k + i] = _dot(nf if link.revolute else ff, link.axis)
        j = i
        while parents[j] >= 0:
            nf, ff = _force_to_parent(frames[j], nf, ff)
            j = parents[j]
            axis = links[j].axis
            out[k + i][k + j] = out[k + j][k + i] = _dot(nf if links[j].revolute else ff, axis)
        if root is not None:  # the column's root rows: F at the root, (force; moment)
            nf, ff = _force_to_parent(frames[j], nf, ff)
            for r, x in enumerate((*ff, *nf)):
                out[r][k + i] = out[k + i][r] = x
    if root is not None:
        m, h, inertia = comp[-1]
        hx = ((0.0, -h[2], h[1]), (h[2], 0.0, -h[0]), (-h[1], h[0], 0.0))  # [h]×
        for r in range(3):
            out[r][r] = m
            for c in range(3):
                out[r][3 + c] = -hx[r][c]
                out[3 + r][c] = hx[r][c]
                out[3 + r][3 + c] = inertia[r][c]
    return out


def _link_inertia(link: LinkConstants) -> list:
    """A link's spatial inertia about its frame's origin in its axes, in the parameters
    [m, h = m c, Ī = I_c + m [c]×ᵀ[c]×] [kg, kg m, kg m²] that :func:`_composites` sums."""
    h = _scale(link.com_m, link.mass_kg)
    gram = _cross_gram(link.com_m, link.com_m)
    inertia = _mat_add(
        link.inertia_com, tuple(tuple(link.mass_kg * x for x in row) for row in gram)
    )
    return [link.mass_kg, h, inertia]


def _composites(comp: list, frames, parents, root: bool, symmetric: bool = False) -> list:
    """Each body's subtree summed into it: ``comp`` (one [m, h, Ī] per link, and with
    ``root`` one more, the root body's, last) is updated from the last link to the first,
    each added into its parent's frame (Q, p): m' = m, h' = Q h + m p, Ī' = Q Ī Qᵀ +
    m [p]×ᵀ[p]× + [p]×ᵀ[Qh]× + [Qh]×ᵀ[p]× (the composite-rigid-body algorithm's step; with
    m = 0 the same step carries a time derivative (0, ḣ, Ī̇) of such an inertia). Without
    ``root``, links on the root are not carried further; with ``symmetric``, each sum's
    entries below the diagonal of Ī are those above it (the same numbers up to round-off,
    with a third fewer operations). Returns ``comp``."""
    n = len(frames)
    for i in range(n - 1, -1, -1):
        if parents[i] < 0 and not root:
            continue
        m, h, inertia = comp[i]
        rot, p = frames[i]
        qh = _mat_vec(rot, h)
        moved = _rotate_inertia(rot, inertia)
        moved = _mat_add(moved, tuple(tuple(m * x for x in row) for row in _cross_gram(p, p)))
        moved = _mat_add(moved, _mat_add(_cross_gram(p, qh), _cross_gram(qh, p)))
        target = comp[parents[i]] if parents[i] >= 0 else comp[n]  # comp[n]: the root
        target[0] = target[0] + m
        target[1] = _add(target[1], _add(qh, _scale(p, m)))
        total = _mat_add(target[2], moved)
        if symmetric:
            total = tuple(tuple(total[min(r, c)][max(r, c)] for c in range(3)) for r in range(3))
        target[2] = total
    return comp


def _motion_axis(link: LinkConstants):
    """The joint's motion axis S as a motion vector (ω, v) in the link's axes: (a, 0)
    revolute, (0, a) prismatic."""
    zero = (0.0, 0.0, 0.0)
    return (link.axis, zero) if link.revolute else (zero, link.axis)


def _inertia_form_times(comp, w, v):
    """An inertia [m, h, Ī] (:func:`_link_inertia`) times a motion vector (ω, v): the force
    (Ī ω + h × v, m v + ω × h)."""
    m, h, inertia = comp
    nf = _add(_mat_vec(inertia, w), _cross(h, v))
    ff = _add(_scale(v, m), _cross(w, h))
    return nf, ff


def coriolis_matrix(links, joints, qd, parents=None, root=None) -> list:
    """The Coriolis matrix C(q, q̇) with C q̇ Newton-Euler's velocity bias and Ṁ − 2C skew,
    in O(n²), link frames: on a fixed base the Christoffel form, C_ij = Σ_k Γ_ijk q̇_k with
    Γ_ijk = ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i); on a free flyer (``root``) the
    matrix of Echeandia and Wensing (2021) for the root's local twist, as
    :class:`bgcrane.rigid.floating.FloatingModel` and Pinocchio's ``computeCoriolisMatrix``.

    The construction (exact: no derivative is taken numerically). Echeandia and Wensing's
    ``C = Σ_i J_iᵀ (I_i J̇_i + B(I_i, V_i) J_i)`` (J̇_i's column a being V_a × S_a, the
    twist of the body axis a moves with, B(I, V) S = ½ (V ×* I S − I (V × S) + S ×* I V))
    gives, with İ = V ×* I − I V× the rate of a body's inertia and sums over body j's
    subtree, column j on and above the diagonal from the force

        G_j = Ic_j Ṡ_j + ½ İc_j S_j + ½ S_j ×* hc_j,   C_kj = S_kᵀ G_j  (k = j or above),

    Ic_j the composite inertia (:func:`_composites`), hc_j = Σ I_i V_i the subtree's
    momentum, Ṡ_j = V_j × S_j, and the part below it from C + Cᵀ = Ṁ, Ṁ_kj = Ṡ_kᵀ Ic_j S_j +
    S_kᵀ (İc_j S_j + Ic_j Ṡ_j):

        C_jk = Ṡ_kᵀ F_j + S_kᵀ H_j,   F_j = Ic_j S_j,   H_j = ½ İc_j S_j − ½ S_j ×* hc_j.

    The composite's rate needs no body's own: with U_j the twist body j inherits (its
    parent's, V_j = U_j + S_j q̇_j), İc_j = U_j ×* Ic_j − Ic_j U_j× + R_j, where R_j, the
    rate relative to U_j, sums q̇_j (S_j ×* Ic_j − Ic_j S_j×) and its children's R carried
    up (an inertia's parameters (0, ḣ, Ī̇), :func:`_inertia_rate`, carried as inertias are);
    so İc_j S_j = U_j ×* F_j − Ic_j Ṡ_j + R_j S_j (Ṡ_j = U_j × S_j), of which only the
    moment is needed: its force ω_S × ḣc (ḣc the subtree's linear momentum, hc's force part)
    equals that of S_j ×* hc_j, so H_j is a pure moment. F, G and H are carried up the
    ancestors as forces, three per pair of joints (the composite-rigid-body algorithm
    carries F alone).

    On a fixed base this C is the Christoffel one: Newton-Euler's bias c(q̇) = C q̇ is the
    quadratic form of the symmetric Γ, whose polarization B(e_j, q̇), column j of the
    Christoffel C, is the Newton-Euler recursion with each velocity product made bilinear,
    term by term the expression above. On a free flyer the root's six axes move with the
    root (Ṡ = V₀ × S), so Echeandia and Wensing's C_ijk is not symmetric in j and k there;
    C q̇ and Ṁ − 2C skew hold all the same.

    Args:
        links, joints, parents: as :func:`bias`.
        qd: the velocities: n joint rates [rad/s or m/s]; with ``root``, nv = n + 6, the
            root origin's velocity and the angular velocity in root axes first
            (:func:`floating_inverse_dynamics`).
        root: None (a fixed base) or the root body's :func:`root_link`.

    Returns:
        C as n (or n + 6) rows of as many values [kg m²/s, kg m/s, kg/s]; entries between
        branches 0.0.
    """
    n = len(links)
    parents = _serial(n) if parents is None else tuple(parents)
    k = 0 if root is None else 6  # the joints' first row
    zero = (0.0, 0.0, 0.0)
    carried = root is not None  # the links on the root add into the root body
    frames = link_frames(links, joints)
    w0, lin0 = (zero, zero) if root is None else (tuple(qd[3:6]), tuple(qd[0:3]))
    inherited, twists = [], []  # U_i and V_i = U_i + S_i q̇_i, (ω, v) in link i's axes
    for i, link in enumerate(links):
        rot, p = frames[i]
        w, lin = (w0, lin0) if parents[i] < 0 else twists[parents[i]]
        u = (_mat_t_vec(rot, w), _mat_t_vec(rot, _add(lin, _cross(w, p))))
        sqd = _scale(link.axis, qd[k + i])
        inherited.append(u)
        twists.append((_add(u[0], sqd), u[1]) if link.revolute else (u[0], _add(u[1], sqd)))
    inherited.append((w0, lin0))  # the root's (a free flyer's: its own twist)
    twists.append((w0, lin0))
    bodies = list(links) if root is None else [*links, root]
    comp = _composites([_link_inertia(b) for b in bodies], frames, parents, carried, True)
    momentum = [
        list(_inertia_form_times(_link_inertia(b), *twists[i])) for i, b in enumerate(bodies)
    ]
    for i in range(n - 1, -1, -1):  # hc: each subtree's momentum
        if parents[i] < 0 and not carried:
            continue
        nv, fv = _force_to_parent(frames[i], *momentum[i])
        target = momentum[parents[i]] if parents[i] >= 0 else momentum[n]
        target[0], target[1] = _add(target[0], nv), _add(target[1], fv)
    axes = [_motion_axis(link) for link in links]
    rate = []  # R_i: q̇_i (S_i ×* Ic_i − Ic_i S_i×), the children's added below
    for i in range(n):
        f_unit = _inertia_form_times(comp[i], *axes[i])[1]  # the unit twist's ḣ = m v + ω × h
        turn = _inertia_rate(comp[i], *axes[i])
        rate.append([0.0, _scale(f_unit, qd[k + i]), _scale3(turn, qd[k + i])])
    rate.append([0.0, zero, (zero, zero, zero)])
    _composites(rate, frames, parents, carried, True)

    def forces(b, s):
        """F, G, H of body b (n: a free flyer's root) for its axis s (a motion vector)."""
        u, (ws, vs) = inherited[b], s
        sd = _motion_cross(u, s)  # Ṡ = V × S = U × S
        f = _inertia_form_times(comp[b], *s)
        d = _inertia_form_times(comp[b], *sd)
        hn, hf = momentum[b]
        # ½ İc S: its moment ½ (U ×* F − Ic Ṡ + R S), its force ½ ω_S × ḣc with ḣc = hc's
        # force part (the subtree's linear momentum), as is ½ S ×* hc's, so that H has none.
        uf = _add(_cross(u[0], f[0]), _cross(u[1], f[1]))
        rs = _inertia_form_times(rate[b], *s)[0]
        half = _scale(_add(_sub(uf, d[0]), rs), 0.5)
        qn = _scale(_add(_cross(ws, hn), _cross(vs, hf)), 0.5)
        g = (_add(d[0], _add(half, qn)), _add(d[1], _cross(ws, hf)))
        return f, g, (_sub(half, qn), zero)

    out = [[0.0] * (n + k) for _ in range(n + k)]
    roots = [(r, ((_unit(r - 3), zero) if r >= 3 else (zero, _unit(r)))) for r in range(k)]

    def entries(col, f, g, h, rows):
        """C's entries between column ``col`` and each axis (row r, axis s) above it."""
        for r, s in rows:
            sd = _motion_cross(inherited[n if r < k else r - k], s)
            out[r][col] = _dot6(s, g)
            out[col][r] = _dot6(sd, f) + _dot6(s, h)

    for i in range(n):
        f, g, h = forces(i, axes[i])
        out[k + i][k + i] = _dot6(axes[i], g)
        j = i
        while parents[j] >= 0:
            f, g, h = (_force_to_parent(frames[j], *x) for x in (f, g, h))
            j = parents[j]
            entries(k + i, f, g, h, [(k + j, axes[j])])
        if root is not None:  # the root's six rows and columns of joint i
            f, g, h = (_force_to_parent(frames[j], *x) for x in (f, g, h))
            entries(k + i, f, g, h, roots)
    for col, s in roots:  # a free flyer's root block: every pair of its axes, one body
        g = forces(n, s)[1]
        for r, sr in roots:
            out[r][col] = _dot6(sr, g)
    return out


def _unit(i: int):
    return tuple(1.0 if j == i else 0.0 for j in range(3))


def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _scale3(m, k):
    return tuple(tuple(x * k for x in row) for row in m)


def _dot6(s, f):
    """A motion vector (ω, v) · a force (n, f): ω·n + v·f."""
    return _dot(s[0], f[0]) + _dot(s[1], f[1])


def _motion_cross(a, b):
    """Motion × motion: (ω, v) × (ω', v') = (ω × ω', ω × v' + v × ω')."""
    return _cross(a[0], b[0]), _add(_cross(a[0], b[1]), _cross(a[1], b[0]))


def _motion_cross_force(s, f):
    """Motion ×* force: (ω, v) ×* (n, f) = (ω × n + v × f, ω × f)."""
    return _add(_cross(s[0], f[0]), _cross(s[1], f[1])), _cross(s[0], f[1])


def _inertia_rate(comp, w, lin):
    """Ī̇ = [ω]×Ī − Ī[ω]× + [v]×ᵀ[h]× + [h]×ᵀ[v]× of a body with inertia [m, h, Ī] about
    its frame's origin moving with the twist (ω, v) there (the frame held fixed: the rate
    of the inertia about the point the frame's origin passes; with ḣ = m v + ω × h, the
    rate V ×* I − I V× of the spatial inertia), 3 rows of 3, symmetric."""
    _, h, inertia = comp
    cols = [_cross(w, (inertia[0][j], inertia[1][j], inertia[2][j])) for j in range(3)]
    turn = tuple(tuple(cols[j][i] + cols[i][j] for j in range(3)) for i in range(3))
    return _mat_add(turn, _mat_add(_cross_gram(lin, h), _cross_gram(h, lin)))


def solve_mass_matrix(m, rhs, parents=None) -> list:
    """x with M x = rhs, by the sparse factorization M = Lᵀ D L of a kinematic tree.

    Featherstone's LTDL (Rigid Body Dynamics Algorithms, §6.5): eliminating from the last
    joint up its ancestors only, so a tree's M factors without fill-in; then Lᵀ y = rhs,
    z = D⁻¹ y, L x = z. No square roots; M must be positive definite (it is, for links with
    mass).

    Args:
        m: M as n rows of n values (not modified). rhs: n values.
        parents: as :func:`bias`.

    Returns:
        x, n values.
    """
    n = len(rhs)
    parents = _serial(n) if parents is None else tuple(parents)
    h = [list(row) for row in m]
    for k in range(n - 1, -1, -1):
        i = parents[k]
        while i >= 0:
            a = h[k][i] / h[k][k]
            j = i
            while j >= 0:
                h[i][j] = h[i][j] - a * h[k][j]
                j = parents[j]
            h[k][i] = a
            i = parents[i]
    x = list(rhs)
    for i in range(n - 1, -1, -1):
        j = parents[i]
        while j >= 0:
            x[j] = x[j] - h[i][j] * x[i]
            j = parents[j]
    x = [x[i] / h[i][i] for i in range(n)]
    for i in range(n):
        j = parents[i]
        while j >= 0:
            x[i] = x[i] - h[i][j] * x[j]
            j = parents[j]
    return x


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _mat_mat(a, b):
    cols = [_mat_vec(a, (b[0][j], b[1][j], b[2][j])) for j in range(3)]
    return tuple((cols[0][i], cols[1][i], cols[2][i]) for i in range(3))
