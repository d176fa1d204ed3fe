"""The closed-loop terms of :mod:`bgcrane.rigid.loops`, written once and compiled for one model.

One source, in scalar arithmetic over the bodies (the math hooks of
:func:`bgcrane.numerics.codegen.ops_for`; no branch on a state's value), for:

* :func:`kinematics`: the closures' anchor offsets Φ (points), the anchor frames of frame
  closures, the rows of G (anchors' relative velocity, linear then angular, world axes),
  γ = −Ġ q̇ from the bodies' bias accelerations (q̈ = 0), the springs' lengths and joint
  efforts;
* :func:`dynamics_terms`: those with the tree's M and h (:func:`bgcrane.rigid.newton_euler.
  mass_matrix` and :func:`~bgcrane.rigid.newton_euler.bias`, the tree kernels' source), the total
  effort f = τ − h + springs and the Baumgarte-corrected γ;
* :func:`kkt_cholesky`: the index-1 solve on given rows of G, λ = K⁻¹ (γ − G M⁻¹ f) with
  K = G M⁻¹ Gᵀ by its Cholesky factor (M⁻¹ by the tree's sparse Lᵀ D L,
  :func:`bgcrane.rigid.joint_space.solve_mass_matrix`), q̈ = M⁻¹ (f + Gᵀ λ).

:class:`LoopKernels` evaluates them on Python floats (the reference path, one state at a
time) or traces them (:class:`bgcrane.numerics.codegen.Trace`) into straight-line C with the model's
numbers folded in (structural zeros vanish: a planar loop's out-of-plane rows are exact
zeros, a tree's unrelated branches never meet), compiled by :func:`bgcrane.rigid.kernels.
build_c_library` (cached on disk) and called through ctypes. The C is scalar IEEE code in the
traced order (no fused multiply-adds), libm's cos, sin and sqrt as Python's ``math`` calls
them, so both paths give the same numbers (``tests/test_loop_kernels.py`` measures it).
The compiled dynamics solve K on the rows of G that are not structurally zero; the caller
checks that these are the rows the state's values select and that K is well conditioned,
else it solves by the singular value decomposition (redundant or singular sets).
"""

from __future__ import annotations

import ctypes
import time
from dataclasses import dataclass

import numpy as np

from bgcrane.errors import InputError
from bgcrane.numerics.codegen import (
    SCALAR_OPS,
    TRACE_OPS,
    Trace,
    Var,
    live_lines,
)
from bgcrane.numerics.compiler import build_c_library, c_compiler
from bgcrane.numerics.emit import c_function_source
from bgcrane.rigid.joint_space import mass_matrix, solve_mass_matrix
from bgcrane.rigid.kernels import _snapped
from bgcrane.rigid.newton_euler import bias, link_constants, link_frames

__all__ = ["LoopKernels", "LoopStructure", "dynamics_terms", "kinematics", "kkt_cholesky"]

_ZERO3 = (0.0, 0.0, 0.0)
_IDENTITY = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _mat_vec(m, x):
    return tuple(m[i][0] * x[0] + m[i][1] * x[1] + m[i][2] * x[2] for i in range(3))


def _mat_mat(a, b):
    return tuple(
        tuple(a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j] for j in range(3))
        for i in range(3)
    )


def _mat_t_mat(a, b):
    """aᵀ b."""
    return tuple(
        tuple(a[0][i] * b[0][j] + a[1][i] * b[1][j] + a[2][i] * b[2][j] for j in range(3))
        for i in range(3)
    )


def _series_sum(terms):
    """Σ terms left to right (0.0 for none)."""
    out = 0.0
    for t in terms:
        out = out + t
    return out


@dataclass(frozen=True)
class LoopStructure:
    """What the terms read of a loop model, as Python numbers and tuples.

    Attributes:
        links: :func:`bgcrane.rigid.newton_euler.link_constants` of the tree (snapped as the tree
            kernels snap them, :data:`bgcrane.rigid.kernels.SNAP`). parents: the tree's parents.
        gravity: gravity [m/s²], 3 floats.
        closures: per closure (body1, anchor1 (R 3×3, p 3), body2, anchor2, is_frame);
            body −1 is the world.
        springs: per spring (body1, point1, body2, point2, k [N/m], l0 [m], c [N s/m]).
    """

    links: tuple
    parents: tuple
    gravity: tuple
    closures: tuple
    springs: tuple

    @classmethod
    def of(cls, mjcf) -> LoopStructure:
        """The structure of a :class:`bgcrane.io.mjcf.MjcfModel`."""

        def pose(a):
            a = np.asarray(a, dtype=float)
            rot = tuple(tuple(float(x) for x in row) for row in a[:3, :3])
            return rot, tuple(float(x) for x in a[:3, 3])

        closures = tuple(
            (int(c.body1), pose(c.anchor1), int(c.body2), pose(c.anchor2), c.kind == "frame")
            for c in mjcf.closures
        )
        springs = tuple(
            (int(s.body1), tuple(float(x) for x in s.point1_m), int(s.body2),
             tuple(float(x) for x in s.point2_m), float(s.stiffness_n_m),
             float(s.rest_length_m), float(s.damping_n_s_m))
            for s in mjcf.springs
        )  # fmt: skip
        return cls(
            links=tuple(_snapped(link) for link in link_constants(mjcf.chain)),
            parents=tuple(int(p) for p in mjcf.chain.parents),
            gravity=tuple(float(g) for g in mjcf.gravity_m_s2),
            closures=closures,
            springs=springs,
        )

    @property
    def n(self) -> int:
        """Tree degrees of freedom."""
        return len(self.links)

    @property
    def m(self) -> int:
        """Closure equations (3 per point, 6 per frame)."""
        return sum(6 if c[4] else 3 for c in self.closures)

    @property
    def frames(self) -> int:
        """Frame closures."""
        return sum(1 for c in self.closures if c[4])

    def ancestors(self, body: int) -> list[int]:
        """The joints that move ``body`` (itself first), none for the world (−1)."""
        out = []
        while body >= 0:
            out.append(body)
            body = self.parents[body]
        return out


def joint_values(st: LoopStructure, q, ops) -> list:
    """Per joint, (cos q, sin q) of a revolute joint, q of a prismatic one."""
    return [(ops.cos(q[i]), ops.sin(q[i])) if link.revolute else q[i]
            for i, link in enumerate(st.links)]  # fmt: skip


def kinematics(st: LoopStructure, joints, v=None, ops=SCALAR_OPS) -> dict:
    """The closure and spring terms at one state, as lists (floats or tracers).

    Body poses down the tree from :func:`bgcrane.rigid.newton_euler.link_frames` (R_i = R_p Q_i,
    p_i = p_p + R_p p_i'), joint columns S_j = (p_j × a_j, a_j) (revolute) or (a_j, 0)
    (prismatic) with a_j = R_j axis, spatial velocities V_i = V_p + S_i q̇_i and bias
    accelerations A_i = A_p + V_i × S_i q̇_i (world axes, at the world origin). A point x of
    body b has velocity Jacobian columns (S_lin + S_ang × x; S_ang) over b's joints and
    classical bias acceleration (a + α × x + ω × (v + ω × x); α).

    Args:
        st: the structure. joints: :func:`joint_values`. v: joint rates (n) or None.
        ops: the math hooks (:func:`bgcrane.numerics.codegen.ops_for`).

    Returns:
        dict of ``point`` (x2 − x1 per closure, 3 each [m]), ``frame_r1`` and ``frame_rel``
        (per frame closure: R1 and R1ᵀ R2, 9 row-major entries each), ``g`` (m rows of n),
        ``length`` (per spring [m]), ``potential`` (gravity's, one value [J]); with v also
        ``gamma`` (m) and ``spring`` (the springs' joint efforts, n [N m or N]).
    """
    n = st.n
    frames = link_frames(st.links, joints)
    rots, poss, cols = [], [], []
    for i, (qrot, p) in enumerate(frames):
        par = st.parents[i]
        if par < 0:
            rot, pos = qrot, p
        else:
            rot = _mat_mat(rots[par], qrot)
            pos = _add(poss[par], _mat_vec(rots[par], p))
        rots.append(rot)
        poss.append(pos)
        axis = _mat_vec(rot, st.links[i].axis)
        cols.append((_cross(pos, axis), axis) if st.links[i].revolute else (axis, _ZERO3))
    vel, acc = [], []
    if v is not None:
        for i in range(n):
            par = st.parents[i]
            lin0, w0 = (_ZERO3, _ZERO3) if par < 0 else vel[par]
            al0, an0 = (_ZERO3, _ZERO3) if par < 0 else acc[par]
            s_lin = tuple(x * v[i] for x in cols[i][0])
            s_ang = tuple(x * v[i] for x in cols[i][1])
            lin, w = _add(lin0, s_lin), _add(w0, s_ang)
            vel.append((lin, w))
            acc.append((_add(al0, _add(_cross(w, s_lin), _cross(lin, s_ang))),
                        _add(an0, _cross(w, s_ang))))  # fmt: skip

    def pose(body):
        return (_IDENTITY, _ZERO3) if body < 0 else (rots[body], poss[body])

    def point(body, local):
        rot, pos = pose(body)
        return _add(pos, _mat_vec(rot, local))

    def jac(body, x):
        """6 rows of n: the point's linear then the body's angular velocity per joint."""
        rows = [[0.0] * n for _ in range(6)]
        for j in st.ancestors(body):
            s_lin, s_ang = cols[j]
            lin = _add(s_lin, _cross(s_ang, x))
            for r in range(3):
                rows[r][j] = lin[r]
                rows[3 + r][j] = s_ang[r]
        return rows

    def bias_acc(body, x):
        if body < 0:
            return [0.0] * 6
        lin, w = vel[body]
        a, alpha = acc[body]
        xdot = _add(lin, _cross(w, x))
        return [*_add(a, _add(_cross(alpha, x), _cross(w, xdot))), *alpha]

    # gravity's potential V = −Σ m_i g · c_i (Pinocchio's zero, as bgcrane.rigid.model's)
    coms = [_add(poss[i], _mat_vec(rots[i], link.com_m)) for i, link in enumerate(st.links)]
    potential = _series_sum(-(link.mass_kg * _dot(st.gravity, coms[i]))
                            for i, link in enumerate(st.links))  # fmt: skip
    out = {"point": [], "frame_r1": [], "frame_rel": [], "g": [], "length": [],
           "potential": [potential]}  # fmt: skip
    if v is not None:
        out["gamma"] = []
        out["spring"] = [0.0] * n
    for b1, (r_a1, p_a1), b2, (r_a2, p_a2), is_frame in st.closures:
        x1, x2 = point(b1, p_a1), point(b2, p_a2)
        out["point"] += list(_sub(x2, x1))
        rows = 6 if is_frame else 3
        if is_frame:
            r1 = _mat_mat(pose(b1)[0], r_a1)
            r2 = _mat_mat(pose(b2)[0], r_a2)
            out["frame_r1"] += [e for row in r1 for e in row]
            out["frame_rel"] += [e for row in _mat_t_mat(r1, r2) for e in row]
        j1, j2 = jac(b1, x1), jac(b2, x2)
        out["g"] += [[j2[r][k] - j1[r][k] for k in range(n)] for r in range(rows)]
        if v is not None:
            c1, c2 = bias_acc(b1, x1), bias_acc(b2, x2)
            out["gamma"] += [-(c2[r] - c1[r]) for r in range(rows)]
    for b1, p1, b2, p2, k, l0, c in st.springs:
        x1, x2 = point(b1, p1), point(b2, p2)
        d = _sub(x2, x1)
        length = ops.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        out["length"].append(length)
        if v is None:
            continue
        u = (d[0] / length, d[1] / length, d[2] / length)
        j1, j2 = jac(b1, x1), jac(b2, x2)
        jrel = [[j2[r][j] - j1[r][j] for j in range(n)] for r in range(3)]
        # uᵀ J_rel per joint, then the rate l̇ = uᵀ J_rel q̇ and T = k (l − l0) + c l̇.
        uj = [u[0] * jrel[0][j] + u[1] * jrel[1][j] + u[2] * jrel[2][j] for j in range(n)]
        rate = _series_sum(uj[j] * v[j] for j in range(n))
        tension = k * (length - l0) + c * rate
        out["spring"] = [out["spring"][j] - tension * uj[j] for j in range(n)]
    return out


def dynamics_terms(st: LoopStructure, joints, v, x, a2, b2, phi_rot, ops=SCALAR_OPS) -> dict:
    """:func:`kinematics` with the tree's M and h: ``m`` (n rows of n), ``f`` = x − h +
    springs (n) [N m or N], ``gv`` = G q̇ (m) and ``gamma`` corrected to γ − a2 G q̇ − b2 Φ
    (Baumgarte's with a2 = 2α, b2 = β²; Φ's rotation rows of frame closures from
    ``phi_rot``, 3 per frame closure [rad]).

    Args:
        st, joints, v: as :func:`kinematics`. x: the joint efforts τ + motors (n).
        a2 [1/s], b2 [1/s²]: the Baumgarte gains (0, 0: none). phi_rot: 3 per frame closure.
    """
    n = st.n
    kin = kinematics(st, joints, v, ops)
    mass = mass_matrix(st.links, joints, st.parents)
    accel0 = tuple(-g for g in st.gravity)
    h = bias(st.links, joints, list(v), _ZERO3, _ZERO3, accel0, None, st.parents)
    kin["m"] = mass
    kin["f"] = [(x[i] - h[i]) + kin["spring"][i] for i in range(n)]
    phi, k_point, k_rot = [], 0, 0
    for c in st.closures:
        phi += kin["point"][k_point : k_point + 3]
        k_point += 3
        if c[4]:
            phi += list(phi_rot[k_rot : k_rot + 3])
            k_rot += 3
    gv = [_series_sum(row[j] * v[j] for j in range(n)) for row in kin["g"]]
    kin["gv"] = gv
    kin["gamma"] = [(kin["gamma"][r] - a2 * gv[r]) - b2 * phi[r] for r in range(len(gv))]
    return kin


def kkt_cholesky(m, g_rows, f, gamma, parents, sqrt) -> dict:
    """M q̈ − Gᵀλ = f, G q̈ = γ on the given rows of G, by the Cholesky factor of K = G M⁻¹ Gᵀ.

    Args:
        m: M (n rows of n). g_rows: the rows of G to solve on. f: efforts (n). gamma: γ on
            those rows. parents: the tree's (M⁻¹ by its sparse Lᵀ D L). sqrt: the hook.

    Returns:
        dict of ``qdd`` (n), ``lam`` (one per row), ``chol`` and ``k`` (the factor L, zero
        above its diagonal, and K, each k × k row by row). On floats, K not positive
        definite raises ValueError or ZeroDivisionError (``math.sqrt`` of a negative, a zero
        pivot); traced, it gives NaN or inf, which the caller detects.
    """
    a_free = solve_mass_matrix(m, f, parents)
    y = [solve_mass_matrix(m, _sparse(row), parents) for row in g_rows]  # M⁻¹ Gᵀ, by columns
    k = len(g_rows)
    n = len(f)
    kmat = [[_series_sum(g_rows[i][p] * y[j][p] for p in range(n)) for j in range(i + 1)]
            for i in range(k)]  # fmt: skip
    low = [[0.0] * (i + 1) for i in range(k)]
    for j in range(k):
        s = kmat[j][j]
        for p in range(j):
            s = s - low[j][p] * low[j][p]
        d = sqrt(s)
        low[j][j] = d
        for i in range(j + 1, k):
            s = kmat[i][j]
            for p in range(j):
                s = s - low[i][p] * low[j][p]
            # a structural zero stays one (no fill-in outside K's pattern): 0 / d = 0 for
            # the d > 0 of a positive definite K; d = 0 shows in the diagonal solves below
            low[i][j] = 0.0 if _is_zero(s) else s / d
    rhs = [gamma[i] - _series_sum(g_rows[i][p] * a_free[p] for p in range(n)) for i in range(k)]
    z = []
    for i in range(k):
        s = rhs[i]
        for p in range(i):
            s = s - low[i][p] * z[p]
        z.append(s / low[i][i])
    lam = [0.0] * k
    for i in range(k - 1, -1, -1):
        s = z[i]
        for p in range(i + 1, k):
            s = s - low[p][i] * lam[p]
        lam[i] = s / low[i][i]
    qdd = list(a_free)
    for r in range(k):
        qdd = [qdd[p] + y[r][p] * lam[r] for p in range(n)]
    return {
        "qdd": qdd,
        "lam": lam,
        "chol": [low[i][j] if j <= i else 0.0 for i in range(k) for j in range(k)],
        "k": [kmat[max(i, j)][min(i, j)] for i in range(k) for j in range(k)],
    }


def _flat(value) -> list:
    if isinstance(value, list | tuple):
        return [e for item in value for e in _flat(item)]
    return [value]


def _is_zero(x) -> bool:
    return not isinstance(x, Var) and x == 0.0


class _Zero(float):
    """A structural zero of a right-hand side: 0.0 that stays itself through the arithmetic of
    :func:`bgcrane.rigid.joint_space.solve_mass_matrix` (0 / d = 0, 0 · x = 0, 0 ± 0 = 0), so that
    M⁻¹ of a sparse column stays sparse in the trace; the tracer's own folding (x · 0 = 0,
    x − 0 = x, 0 − x = −x) sees it as the number 0. Exact for the nonzero pivots of a
    positive definite M (only the sign of a zero may differ)."""

    __slots__ = ()

    def __truediv__(self, other):
        return self

    def __mul__(self, other):
        return self if not isinstance(other, Var) else NotImplemented

    __rmul__ = __mul__

    def __add__(self, other):
        return self if _is_zero(other) else NotImplemented

    __radd__ = __add__

    def __sub__(self, other):
        return self if _is_zero(other) else NotImplemented

    def __neg__(self):
        return self


_ZERO = _Zero(0.0)


def _sparse(column) -> list:
    """The column with its zeros as :class:`_Zero`."""
    return [_ZERO if _is_zero(x) else x for x in column]


class LoopKernels:
    """The loop terms of one model, compiled to C (or None where no C compiler works).

    Two exported functions, each ``void f(const double *in, double *out)``:

    * ``position`` (in: q) → point, frame_r1, frame_rel, g, length, potential;
    * ``dynamics`` (in: q, v, x, a2, b2, phi_rot) → those,
      gamma (corrected; γ itself with a2 = b2 = 0), spring, gv, m, f, then the Cholesky
      solve on :attr:`live` rows: qdd, lam, chol, k.

    Attributes:
        structure: the :class:`LoopStructure`. live: the rows of G not structurally zero
            (the dynamics kernel's K rows). layouts: per function, the outputs' names and
            (start, stop) in ``out``. compile_seconds: tracing and compiling (or loading) [s].
    """

    POSITION = ("point", "frame_r1", "frame_rel", "g", "length", "potential")
    DYNAMICS = (*POSITION, "gamma", "spring", "gv", "m", "f", "qdd", "lam", "chol", "k")

    def __init__(self, structure: LoopStructure):
        self.structure = structure
        start = time.perf_counter()
        st, n = structure, structure.n
        trace = Trace()
        q = [trace.var(f"q{i}") for i in range(n)]
        v = [trace.var(f"v{i}") for i in range(n)]
        x = [trace.var(f"x{i}") for i in range(n)]
        a2, b2 = trace.var("a2"), trace.var("b2")
        phi_rot = [trace.var(f"r{i}") for i in range(3 * st.frames)]
        joints = joint_values(st, q, TRACE_OPS)
        sources, self.layouts, self._sizes = [], {}, {}
        pos = kinematics(st, joints, None, TRACE_OPS)
        dyn = dynamics_terms(st, joints, v, x, a2, b2, phi_rot, TRACE_OPS)
        self.live = tuple(r for r, row in enumerate(dyn["g"]) if not all(map(_is_zero, row)))
        rows = [dyn["g"][r] for r in self.live]
        gam = [dyn["gamma"][r] for r in self.live]
        dyn.update(kkt_cholesky(dyn["m"], rows, dyn["f"], gam, st.parents, TRACE_OPS.sqrt))
        inputs = {
            "position": [f"q{i}" for i in range(n)],
            "dynamics": [f"q{i}" for i in range(n)] + [f"v{i}" for i in range(n)]
            + [f"x{i}" for i in range(n)] + ["a2", "b2"]
            + [f"r{i}" for i in range(3 * st.frames)],
        }  # fmt: skip
        for name, terms, keys in (
            ("position", pos, self.POSITION),
            ("dynamics", dyn, self.DYNAMICS),
        ):
            outs, layout = [], {}
            for key in keys:
                vals = _flat(terms[key])
                layout[key] = (len(outs), len(outs) + len(vals))
                outs += vals
            self.layouts[name], self._sizes[name] = layout, len(outs)
            lines = live_lines(trace.lines, outs)
            sources.append(c_function_source(f"blk_{name}", inputs[name], lines, outs))
            sources.append(
                f"void {name}(const double *in, double *out) {{ blk_{name}(in, out); }}\n"
            )
        self.inputs = {k: len(v) for k, v in inputs.items()}
        header = "/* Loop terms generated by bgcrane.rigid.loop_kernels. */\n#include <math.h>\n"
        self.source = header + "\n".join(sources)
        path = build_c_library(self.source)
        self._lib = ctypes.CDLL(str(path))
        self._fns = {}
        for name in self.layouts:
            fn = getattr(self._lib, name)
            fn.restype = None
            fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
            self._fns[name] = fn
        self.compile_seconds = time.perf_counter() - start

    @classmethod
    def build(cls, structure: LoopStructure) -> LoopKernels | None:
        """The kernels, or None when no C compiler works."""
        if c_compiler() is None:
            return None
        return cls(structure)

    def run(self, name: str, inputs: np.ndarray) -> np.ndarray:
        """Function ``name`` on the C-contiguous float64 ``inputs``; the flat outputs.

        Raises:
            InputError: ``inputs`` is not the function's count of float64s (the C reads
                exactly that many: a short buffer would be read past its end).
        """
        if inputs.dtype != np.float64 or inputs.shape != (self.inputs[name],):
            raise InputError(f"{name} inputs", f"{self.inputs[name]} float64s", inputs.shape)
        inputs = np.ascontiguousarray(inputs)
        out = np.empty(self._sizes[name])
        self._fns[name](inputs.ctypes.data, out.ctypes.data)
        return out


def reference_terms(st: LoopStructure, q, v=None) -> dict:
    """:func:`kinematics` on Python floats (the reference path), as lists."""
    qs = [float(x) for x in q]
    vs = None if v is None else [float(x) for x in v]
    return kinematics(st, joint_values(st, qs, SCALAR_OPS), vs, SCALAR_OPS)


def reference_dynamics(st: LoopStructure, q, v, x, a2, b2, phi_rot) -> dict:
    """:func:`dynamics_terms` on Python floats (the reference path), as lists."""
    qs = [float(e) for e in q]
    joints = joint_values(st, qs, SCALAR_OPS)
    vs, xs, rs = ([float(e) for e in a] for a in (v, x, phi_rot))
    return dynamics_terms(st, joints, vs, xs, float(a2), float(b2), rs, SCALAR_OPS)
