"""The joint-space matrices of a kinematic tree in link frames, in scalar arithmetic.

On the link frames and force recursion of :mod:`bgcrane.rigid.newton_euler` (the same
evaluators: Python floats, numpy columns, the tracers of :mod:`bgcrane.numerics.codegen`):
the mass matrix M(q) by the composite-rigid-body algorithm (CRBA, :func:`mass_matrix`), the
Coriolis matrix C(q, q̇) in O(n²) (:func:`coriolis_matrix`: Christoffel's on a fixed base,
Echeandia and Wensing's on a free flyer) and Featherstone's sparse Lᵀ D L solve of M x = b
(:func:`solve_mass_matrix`). Newton-Euler gives the vectors (τ, C q̇ + g); this module the
matrices and the solve.
"""

from __future__ import annotations

from bgcrane.rigid.newton_euler import (
    LinkConstants,
    _add,
    _cross,
    _dot,
    _force_to_parent,
    _mat_mat,
    _mat_t_vec,
    _mat_vec,
    _scale,
    _serial,
    link_frames,
)

__all__ = ["coriolis_matrix", "mass_matrix", "solve_mass_matrix"]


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


def mass_matrix(links, joints, parents=None, root=None) -> list:
    """The joint-space mass matrix M(q) by the composite-rigid-body algorithm, link frames.

    Each link's inertia about its frame's origin, as (m, h = m c, Ī = I_c + m [c]×ᵀ[c]×), is
    added into its parent's frame (Q, p): h' = Q h + m p, Ī' = Q Ī Qᵀ + m [p]×ᵀ[p]× +
    [p]×ᵀ[Qh]× + [Qh]×ᵀ[p]× (no division: a massless link is no special case); then
    F = Iᶜ_i S_i = (Ī ω + h × v, m v + ω × h), M_ii = S_iᵀ F, and F carried to each ancestor j
    gives M_ij = M_ji = S_jᵀ F. Entries of links on different branches stay 0.0 (a Python
    float: the code generator folds them away).

    With ``root`` (:func:`~bgcrane.rigid.newton_euler.root_link`: a free-flyer root body) M
    is the floating tree's, nv = n + 6 rows, the root's six (linear, angular in root axes,
    Pinocchio's order) first: the root block is the whole tree's composite inertia at the
    root origin, [[m 1, −[h]×], [[h]×, Ī]], and joint i's column there its F carried up to
    the root.

    Args:
        links, joints, parents: as :func:`~bgcrane.rigid.newton_euler.bias`.
        root: None (a fixed base) or the root body's :func:`~bgcrane.rigid.newton_euler.root_link`.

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
        links, joints, parents: as :func:`~bgcrane.rigid.newton_euler.bias`.
        qd: the velocities: n joint rates [rad/s or m/s]; with ``root``, nv = n + 6, the
            root origin's velocity and the angular velocity in root axes first
            (:func:`~bgcrane.rigid.newton_euler.floating_inverse_dynamics`).
        root: None (a fixed base) or the root body's :func:`~bgcrane.rigid.newton_euler.root_link`.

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
        parents: as :func:`~bgcrane.rigid.newton_euler.bias`.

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
