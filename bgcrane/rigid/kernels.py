"""Compiled dynamics of any robot file: the recursive algorithms traced for one model.

:mod:`bgcrane.rigid.newton_euler` holds the algorithms once, in scalar arithmetic over link frames:
Newton-Euler (RNEA) on a kinematic tree, the composite-rigid-body algorithm (CRBA) for M and
Featherstone's sparse Lᵀ D L solve. :class:`ModelKernels` runs them for one model in one of
two ways, from that one source:

* ``numpy``: on columns of a batch (each scalar an array over the batch), no compiler;
* ``c`` and ``numba``: traced once on :mod:`bgcrane.numerics.codegen` tracers into straight-line
  code with the model's numbers folded in (its structural zeros and ones, the axes and origins,
  vanish), then compiled as a loop over the batch and run on threads (the loops release the
  GIL): by the system's C compiler (``$CC`` or ``cc``, :data:`bgcrane.numerics.compiler.C_FLAGS` and
  ``-march=native``:
  four rows per pass as one vector of lanes per scalar, IEEE
  arithmetic in the traced order, no fused multiply-adds) into a shared library loaded with
  ctypes, or by numba. Both keep the compiled code on disk
  (:func:`bgcrane.paths.kernel_cache_dir`), so a second process loads it. The C compiler
  takes ~0.2 s for a 9-joint tree where numba's LLVM pipeline takes ~40 s on the same
  straight-line code, so ``auto`` prefers it.

The functions (each over a batch, the last axis n = the model's dof):

* ``mass_matrix(q)`` (batch, n, n) [kg m², kg m, kg];
* ``gravity(q)`` g(q) (batch, n) [N m or N], so that M q̈ + C q̇ + g = τ;
* ``coriolis_force(q, v)`` C(q, q̇) q̇ (batch, n);
* ``bias(q, v)`` C q̇ + g (batch, n);
* ``inverse_dynamics(q, v, a)`` τ = M a + C q̇ + g (batch, n);
* ``forward_dynamics(q, v, tau)`` q̈ = M⁻¹ (τ − C q̇ − g) (batch, n);
* ``static_terms(q, v)`` (M, C q̇, g) in one pass (the joint frames and their sines shared),
  as :func:`bgcrane.crane.static_terms.crane_static_terms` gives them for the crane;
* ``coriolis_matrix(q, v)`` C(q, q̇) (batch, n, n): Christoffel's on a fixed base,
  Echeandia and Wensing's on a free flyer (:func:`bgcrane.rigid.newton_euler.coriolis_matrix`,
  O(n²) in link frames: the composite inertia, its rate and the subtree's momentum carried
  up, no ∂M/∂q);
* ``rollout(q0, v0, ...)``: RK4 over a batch of initial states (:meth:`ModelKernels.rollout`).

Revolute, continuous and prismatic joints, chains and trees (the loader's models), on a
fixed base or a free flyer (:class:`bgcrane.rigid.floating.FloatingModel`, Pinocchio's q, v and
wrench order; its rollouts integrate the root quaternion in R⁴ and normalize it, as
:meth:`bgcrane.rigid.floating.FloatingModel.rollout` does); the model's gravity.
:class:`bgcrane.rigid.model.Model` (and ``FloatingModel``) runs them for batches of at least
:data:`bgcrane.rigid.model.KERNEL_BATCH` states (:meth:`bgcrane.rigid.model.Model.kernels`); its
spatial-algebra path (``Model.fast = False``, and every smaller batch) is the reference the
tests hold these kernels to, and both are checked against Pinocchio.
"""

from __future__ import annotations

import ctypes
import dataclasses
import itertools
import os
import re
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from bgcrane.errors import InputError
from bgcrane.numerics.codegen import (
    TRACE_OPS,
    Trace,
    _c_expr,
    _operand,
    compile_module,
    live_lines,
    resolve_backend,
)
from bgcrane.numerics.compiler import build_c_library, c_compiler
from bgcrane.numerics.spatial import check_root_quaternions
from bgcrane.rigid.newton_euler import (
    bias,
    configuration_rate,
    coriolis_matrix,
    floating_inverse_dynamics,
    floating_parents,
    link_constants,
    mass_matrix,
    quaternion_rotation,
    root_link,
    solve_mass_matrix,
    unit_quaternion,
)

__all__ = [
    "C_LIBRARIES",
    "FUNCTIONS",
    "LANES",
    "ModelKernels",
]

#: The kernels and the inputs each reads (q, v: joint positions and rates; x: accelerations
#: or efforts).
FUNCTIONS = {
    "mass_matrix": ("q",),
    "gravity": ("q",),
    "coriolis_force": ("q", "v"),
    "bias": ("q", "v"),
    "inverse_dynamics": ("q", "v", "x"),
    "forward_dynamics": ("q", "v", "x"),
    "static_terms": ("q", "v"),
    "coriolis_matrix": ("q", "v"),
}

#: The kernels whose result is an (n, n) matrix per row of the batch (the others give n
#: values; ``static_terms`` gives n² + 2n).
MATRICES = ("mass_matrix", "coriolis_matrix")

_SIGNATURE = "void(f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1])"

#: The C backend's libraries: each a group of kernels compiled as one translation unit (one
#: compiler process each, in parallel). Two groups of about equal size for two cores, and no
#: traced body in two of them: ``static_terms`` calls the blocks of ``mass_matrix``,
#: ``coriolis_force`` and ``gravity``, and ``rollout`` the block of ``forward_dynamics``, in
#: the same library (:data:`C_BLOCKS`). A call compiles the library of its kernel. The
#: Coriolis matrix, two thirds the size of either (it shares no block), is a third, so that
#: :meth:`bgcrane.rigid.model.Model.coriolis_matrix` compiles it alone.
C_LIBRARIES = (
    ("mass_matrix", "gravity", "coriolis_force", "bias", "static_terms"),
    ("inverse_dynamics", "forward_dynamics", "rollout"),
    ("coriolis_matrix",),
)

#: The blocks (traced bodies) a C kernel's loop calls, when not its own, in output order.
C_BLOCKS = {
    "static_terms": ("mass_matrix", "coriolis_force", "gravity"),
    "rollout": ("forward_dynamics",),
}

#: The blocks a free flyer's rollout calls: the root quaternion divided by its norm (each
#: stage's, and the state's after each step), dq/dt and the forward dynamics (traced from
#: :func:`bgcrane.rigid.newton_euler.unit_quaternion` and :func:`~bgcrane.rigid.newton_euler.
#: configuration_rate`, as :meth:`bgcrane.rigid.floating.FloatingModel.rollout` computes them).
FLOATING_ROLLOUT_BLOCKS = ("unit_quaternion", "configuration_rate", "forward_dynamics")

#: Rows of a batch one pass of a generated C kernel computes, as one vector per scalar
#: (GCC/Clang vector extensions: 4 doubles are one AVX register, two SSE2 ones).
LANES = 4


class ModelKernels:
    """The dynamics of one model over batches, compiled (numba) or vectorized (numpy).

    Args:
        model: a :class:`bgcrane.rigid.model.Model` with a fixed base.
        backend: ``"c"``, ``"numba"``, ``"numpy"`` or ``"auto"`` (C when a compiler works,
            else numba when it imports, else numpy).
        threads: threads a batch is split over (numba); default all cores.
        lanes: rows of a batch one pass of the C code computes (default :data:`LANES`; 1:
            scalar code, the same results bitwise).

    Attributes:
        backend: the backend that runs.
        compile_seconds: time spent tracing, generating and compiling (or loading from the
            on-disk cache) so far [s].

    Raises:
        InputError: ``"numba"`` without numba installed, ``"c"`` without a working C
            compiler, or lanes not 1, 2, 4 or 8.
    """

    def __init__(
        self, model, *, backend: str = "auto", threads: int | None = None, lanes: int = LANES
    ):
        self.model = model
        #: A free-flyer root (:class:`bgcrane.rigid.floating.FloatingModel`): q (batch, nq = n + 7),
        #: v, accelerations, efforts and results (batch, nv = n + 6), Pinocchio's order.
        self.floating = bool(getattr(model, "floating", False))
        self.nq = int(model.nq) if self.floating else int(model.dof)
        #: The width of v, x and of every result's rows (the dof; nv on a floating base).
        self.n = int(model.nv) if self.floating else int(model.dof)
        if backend not in ("auto", "c", "numba", "numpy"):
            raise InputError("backend", "one of ('auto', 'c', 'numba', 'numpy')", repr(backend))
        if backend == "c" or (backend == "auto" and c_compiler() is not None):
            if c_compiler() is None:
                raise InputError("backend", "'c' with a C compiler ($CC or cc)", "none works")
            self.backend = "c"
        else:
            self.backend = resolve_backend(backend, ("auto", "numba", "numpy"), "numpy")
        self.threads = max(1, int(threads or os.cpu_count() or 1))
        if lanes not in (1, 2, 4, 8):
            raise InputError("lanes", "1, 2, 4 or 8", lanes)
        self.lanes = int(lanes)
        self._links = tuple(_snapped(link) for link in link_constants(model.chain))
        self._parents = tuple(model.chain.parents)
        self._accel0 = tuple(float(x) for x in -np.asarray(model.gravity_m_s2, dtype=float))
        self._gravity = tuple(float(x) for x in model.gravity_m_s2)
        self._root = _snapped(root_link(model.chain.base_body)) if self.floating else None
        self._module = None
        self._libraries: list = []  # the loaded C libraries, kept alive
        self._compiled: dict[str, object] = {}
        self.compile_seconds = 0.0
        self._pool: ThreadPoolExecutor | None = None
        self._pool_pid = os.getpid()

    # -- the one source ------------------------------------------------------------------------
    def _evaluate(self, name: str, q, v, x, ops) -> list:
        """The outputs of kernel ``name`` as a flat list, for scalars, arrays or tracers."""
        links, parents, n = self._links, self._parents, self.n
        k = 7 if self.floating else 0  # the joints' first entry of q
        joints = [
            (ops.cos(q[k + i]), ops.sin(q[k + i])) if link.revolute else q[k + i]
            for i, link in enumerate(links)
        ]
        if self.floating:
            return self._evaluate_floating(name, q, v, x, joints, ops)
        zero3 = (0.0, 0.0, 0.0)
        if name == "mass_matrix":
            return [e for row in mass_matrix(links, joints, parents) for e in row]
        if name == "gravity":
            return bias(links, joints, [0.0] * n, zero3, zero3, self._accel0, None, parents)
        if name == "coriolis_force":
            return bias(links, joints, list(v), zero3, zero3, zero3, None, parents)
        if name == "bias":
            return bias(links, joints, list(v), zero3, zero3, self._accel0, None, parents)
        if name == "inverse_dynamics":
            return bias(links, joints, list(v), zero3, zero3, self._accel0, list(x), parents)
        if name == "forward_dynamics":
            b = bias(links, joints, list(v), zero3, zero3, self._accel0, None, parents)
            m = mass_matrix(links, joints, parents)
            return solve_mass_matrix(m, [x[i] - b[i] for i in range(n)], parents)
        if name == "static_terms":
            m = mass_matrix(links, joints, parents)
            c = bias(links, joints, list(v), zero3, zero3, zero3, None, parents)
            g = bias(links, joints, [0.0] * n, zero3, zero3, self._accel0, None, parents)
            return [e for row in m for e in row] + list(c) + list(g)
        if name == "coriolis_matrix":
            return [e for row in coriolis_matrix(links, joints, list(v), parents) for e in row]
        raise InputError("kernel", f"one of {sorted(FUNCTIONS)}", name)

    def _evaluate_floating(self, name: str, q, v, x, joints, ops) -> list:
        """:meth:`_evaluate` on a free-flyer root (:func:`floating_inverse_dynamics`), and
        the rollout's blocks (:data:`FLOATING_ROLLOUT_BLOCKS`): ``unit_quaternion`` (q with
        its root quaternion divided by its norm) and ``configuration_rate`` (dq/dt)."""
        links, parents, root, n = self._links, self._parents, self._root, self.n
        rot = quaternion_rotation(q[3], q[4], q[5], q[6])
        grav, zero = self._gravity, [0.0] * n

        def rnea(vel, acc, g):
            return floating_inverse_dynamics(root, links, joints, rot, vel, acc, g, parents)

        def mass():
            return mass_matrix(links, joints, parents, root=root)

        if name == "mass_matrix":
            return [e for row in mass() for e in row]
        if name == "gravity":
            return rnea(zero, None, grav)
        if name == "coriolis_force":
            return rnea(list(v), None, None)
        if name == "bias":
            return rnea(list(v), None, grav)
        if name == "inverse_dynamics":
            return rnea(list(v), list(x), grav)
        if name == "forward_dynamics":
            b = rnea(list(v), None, grav)
            rhs = [x[i] - b[i] for i in range(n)]
            return solve_mass_matrix(mass(), rhs, floating_parents(parents))
        if name == "static_terms":
            m = mass()
            return (
                [e for row in m for e in row] + rnea(list(v), None, None) + rnea(zero, None, grav)
            )
        if name == "coriolis_matrix":
            c = coriolis_matrix(links, joints, list(v), parents, root=root)
            return [e for row in c for e in row]
        if name == "unit_quaternion":
            return [*q[:3], *unit_quaternion(q[3], q[4], q[5], q[6], ops.sqrt), *q[7:]]
        if name == "configuration_rate":
            return configuration_rate(list(q), list(v))
        raise InputError("kernel", f"one of {sorted(FUNCTIONS)}", name)

    def _size(self, name: str) -> int:
        """The number of doubles kernel ``name`` writes per row of the batch."""
        n = self.n
        return n * n if name in MATRICES else n * n + 2 * n if name == "static_terms" else n

    # -- generated source ------------------------------------------------------------------
    def _traced(self, name: str):
        """Kernel ``name`` traced: its inputs (q, v, x as lists of tracers), the live lines,
        the outputs, and the names of the inputs the lines or outputs read."""
        trace = Trace()
        q = [trace.var(f"q{i}") for i in range(self.nq)]
        v = [trace.var(f"v{i}") for i in range(self.n)]
        x = [trace.var(f"x{i}") for i in range(self.n)]
        outs = self._evaluate(name, q, v, x, TRACE_OPS)
        lines = live_lines(trace.lines, outs)
        used = {tok for line in lines for tok in _tokens(line.split(" = ", 1)[1])}
        used |= {o.name for o in outs if hasattr(o, "name")}
        return (q, v, x), lines, outs, used

    def source(self) -> str:
        """The generated module: one loop over the batch per kernel, the traced body inside,
        ``name(q, v, x, out)`` with q, v, x (batch, n) and out (batch, size) C-contiguous."""
        n = self.n
        parts = [
            f'"""Kernels of {self.model.name!r} generated by bgcrane.rigid.kernels (n = {n})."""'
        ]
        for name in FUNCTIONS:
            (q, v, x), lines, outs, used = self._traced(name)
            body = [f"def {name}(q, v, x, out):", "    for b in range(q.shape[0]):"]
            for arr, vars_ in (("q", q), ("v", v), ("x", x)):
                body += [
                    f"        {var.name} = {arr}[b, {i}]"
                    for i, var in enumerate(vars_)
                    if var.name in used
                ]
            body += [f"        {line}" for line in lines]
            body += [f"        out[b, {j}] = {_operand(o)}" for j, o in enumerate(outs)]
            parts.append("\n".join(body))
        return "\n\n\n".join(parts) + "\n"

    def _c_block(self, fname: str) -> str:
        """Kernel ``fname``'s traced body as ``static void blk_<fname>(const bgv *in, bgv
        *vout, double *out, long stride, int real)``: in = (q (nq), v (n), x (n)) of
        :data:`LANES` rows, one vector each; the flat outputs to ``vout`` as vectors, or
        (``vout`` NULL) those of the first ``real`` rows to ``out + l * stride`` (row l).
        Not inlined (``BG_NOINLINE``), so a body two loops of a library share (the mass
        matrix by ``mass_matrix`` and ``static_terms``, the forward dynamics by
        ``forward_dynamics`` and ``rollout``) is compiled once."""
        (q, v, x), lines, outs, used = self._traced(fname)
        names = [var.name for var in (*q, *v, *x)]

        def value(o, lane):
            if hasattr(o, "name"):
                return f"BG_LANE({o.name}, l)" if lane else o.name
            return _operand(o) if lane else f"(bgv){{0}} + {_operand(o)}"

        return "\n".join(
            [
                f"static BG_NOINLINE void blk_{fname}(const bgv *in, bgv *vout, double *out,"
                " long stride, int real)",
                "{",
                *(f"    const bgv {nm} = in[{i}];" for i, nm in enumerate(names) if nm in used),
                *(line[4:] for line in _c_body(lines)),
                "    if (vout) {",
                *(f"        vout[{j}] = {value(o, False)};" for j, o in enumerate(outs)),
                "        return;",
                "    }",
                "    for (int l = 0; l < real; ++l) {",
                *(f"        out[l * stride + {j}] = {value(o, True)};" for j, o in enumerate(outs)),
                "    }",
                "}",
            ]
        )

    def _c_loop(self, fname: str) -> str:
        """The exported ``void fname(q, v, x, out, lo, hi)``: rows lo..hi, :data:`LANES` at
        a time, through the blocks of :data:`C_BLOCKS`. Each input vector is built from its
        rows at once (``BG_ROWS``) and stored whole, which the block's loads forward."""
        n, nq = self.n, self.nq
        size = self._size(fname)
        loads = [
            f"        {{ const bgv e = BG_ROWS({arr}, {width}, {i}); in[{at + i}] = e; }}"
            for arr, width, at in (("q", nq, 0), ("v", n, nq), ("x", n, nq + n))
            if arr in FUNCTIONS[fname]
            for i in range(width)
        ]
        calls, at = [], 0
        for block in C_BLOCKS.get(fname, (fname,)):
            calls.append(f"        blk_{block}(in, 0, out + b * {size} + {at}, {size}, real);")
            at += self._size(block)
        return "\n".join(
            [
                f"void {fname}(const double *q, const double *v, const double *x, double *out,"
                " long lo, long hi)",
                "{",
                "    (void)q; (void)v; (void)x;",
                "    for (long b = lo; b < hi; b += BG_LANES) {",
                "        long r[BG_LANES];",
                "        for (int l = 0; l < BG_LANES; ++l) r[l] = b + l < hi ? b + l : hi - 1;",
                "        const int real = hi - b < BG_LANES ? (int)(hi - b) : BG_LANES;",
                f"        bgv in[{nq + 2 * n}];",
                *loads,
                *calls,
                "    }",
                "}",
            ]
        )

    def c_source(self, name: str | None = None) -> str:
        """The generated C of kernel ``name`` (``'rollout'`` for the RK4 loop; a tuple of
        names for one library of several, :data:`C_LIBRARIES`; all kernels when None):
        ``void name(const double *q, const double *v, const double *x, double *out, long lo,
        long hi)``, rows lo..hi of row-major (batch, n) inputs and (batch, size) output.

        Each traced body is one block (:meth:`_c_block`), compiled once per library however
        many loops call it. The code runs on :data:`LANES` rows at once: each traced scalar
        is a GCC/Clang vector of that many doubles (``BG_LANES``; plain ``double`` when the
        compiler has no vector extension, or with ``-DBG_LANES=1``), each operation one
        elementwise vector operation. IEEE arithmetic is the same in every lane as in scalar
        code (no fused multiply-adds), so with the same cos and sin every row's result is
        bitwise the one a row-at-a-time loop gives. cos and sin: libmvec's 4-lane calls with
        ``-DBG_MVEC`` (:func:`bgcrane.numerics.compiler.c_flags`), else glibc's ``sincos`` lane by
        lane; a short last block repeats its last row and stores only the real ones."""
        if name is None:
            names = tuple(FUNCTIONS)
        elif isinstance(name, str):
            names = (name,)
        else:
            names = tuple(name)
        for fname in names:
            if fname != "rollout" and fname not in FUNCTIONS:
                raise InputError("kernel", f"one of {sorted(FUNCTIONS)} or 'rollout'", fname)
        blocks = dict.fromkeys(b for f in names for b in self._blocks(f))
        parts = [
            f"/* Kernels of {self.model.name!r} generated by bgcrane.rigid.kernels (n = {self.n}). "
            "*/",
            f"#define BG_LANES {self.lanes}",
            _C_PRELUDE,
            *(self._c_block(b) for b in blocks),
            *(self._rollout_loop() if f == "rollout" else self._c_loop(f) for f in names),
        ]
        return "\n\n".join(parts) + "\n"

    def _blocks(self, fname: str) -> tuple[str, ...]:
        """The traced blocks kernel ``fname``'s C loop calls (:data:`C_BLOCKS`; a free
        flyer's rollout: :data:`FLOATING_ROLLOUT_BLOCKS`)."""
        if fname == "rollout" and self.floating:
            return FLOATING_ROLLOUT_BLOCKS
        return C_BLOCKS.get(fname, (fname,))

    def _c_libraries(self, names) -> None:
        """Build (or load from the cache) the C libraries of ``names`` ('rollout' among them
        for the RK4 loop), one compiler process per library, in parallel."""

        wanted = {n for n in names if n not in self._compiled}
        if not wanted:
            return
        start = time.perf_counter()
        groups = [group for group in C_LIBRARIES if wanted & set(group)]
        sources = [self.c_source(group) for group in groups]
        # the longest first, so that no compiler is left alone with a long one at the end
        order = sorted(range(len(groups)), key=lambda i: -len(sources[i]))
        with ThreadPoolExecutor(max(1, min(len(groups), os.cpu_count() or 1))) as pool:
            built = list(pool.map(build_c_library, [sources[i] for i in order]))
        paths = {}
        for i, path in zip(order, built, strict=True):
            paths.update(dict.fromkeys(groups[i], path))
        libs = {path: ctypes.CDLL(str(path)) for path in dict.fromkeys(built)}
        for name, path in paths.items():
            raw = getattr(libs[path], name)
            raw.restype = None
            if name == "rollout":
                raw.argtypes = [ctypes.c_void_p] * 3 + [ctypes.c_long, ctypes.c_long,
                                ctypes.c_double, ctypes.c_long, ctypes.c_long] + [
                                ctypes.c_void_p] * 3 + [ctypes.c_long, ctypes.c_long]  # fmt: skip
                self._compiled[name] = raw
            else:
                raw.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_long, ctypes.c_long]

                def fn(q, v, x, out, raw=raw):
                    raw(q.ctypes.data, v.ctypes.data, x.ctypes.data, out.ctypes.data, 0, len(q))

                self._compiled[name] = fn
        self._libraries.extend(libs.values())
        self.compile_seconds += time.perf_counter() - start

    def _function(self, name: str):
        fn = self._compiled.get(name)
        if fn is not None:
            return fn
        if self.backend == "c":
            self._c_libraries([name])
            return self._compiled[name]
        start = time.perf_counter()
        if self._module is None:
            self._module = compile_module(
                self.source(), signatures=dict.fromkeys(FUNCTIONS, _SIGNATURE), helpers=()
            )
        fn, _ = self._module.function(name)
        self.compile_seconds += time.perf_counter() - start
        self._compiled[name] = fn
        return fn

    def compile(self) -> float:
        """Compile (or load) every kernel now (on ``c``: and the rollout loop, the libraries
        in parallel); returns the seconds it took."""
        start = time.perf_counter()
        if self.backend == "c":
            self._c_libraries([*FUNCTIONS, "rollout"])
        elif self.backend == "numba":
            for name in FUNCTIONS:
                self._function(name)
        return time.perf_counter() - start

    @property
    def compiled(self) -> tuple[str, ...]:
        """The kernels compiled (or loaded) so far in this process, by name."""
        return tuple(self._compiled)

    # -- evaluation ------------------------------------------------------------------------
    def _batch(self, name: str, *arrays, checked: bool = False) -> tuple[np.ndarray, bool]:
        single = np.ndim(arrays[0]) == 1
        out = []
        for label, a in zip(FUNCTIONS[name], arrays, strict=True):
            a = np.ascontiguousarray(np.atleast_2d(np.asarray(a, dtype=float)))
            width = self.nq if label == "q" else self.n
            if a.ndim != 2 or a.shape[1] != width:
                raise InputError(label, f"shape (n,) or (batch, n) with n = {width}", a.shape)
            out.append(a)
        if len({a.shape[0] for a in out}) != 1:
            raise InputError("batch", "the same batch size for every input", [a.shape for a in out])
        if self.floating and not checked:
            check_root_quaternions(out[0])
        return out, single

    def _run(self, name: str, *arrays, checked: bool = False) -> np.ndarray:
        """Kernel ``name`` over the batch; ``checked``: the caller (``FloatingModel``) has
        already refused root quaternions off unit norm, so they are not checked twice."""
        inputs, single = self._batch(name, *arrays, checked=checked)
        batch = inputs[0].shape[0]
        size = self._size(name)
        while len(inputs) < 3:
            inputs.append(inputs[0])
        if self.backend == "numpy":
            cols = [[a[:, i] for i in range(a.shape[1])] for a in inputs]
            vals = self._evaluate(name, *cols, np)
            res = np.empty((batch, size))
            for j, val in enumerate(vals):
                res[:, j] = val
        else:
            fn = self._function(name)
            res = np.empty((batch, size))
            chunks = max(1, batch // 1024)  # below ~1000 rows a thread costs more than it saves

            def part(lo, hi):
                fn(*(a[lo:hi] for a in inputs), res[lo:hi])

            self._split(batch, part, chunks)
        if name in MATRICES:
            res = res.reshape(batch, self.n, self.n)
        if name == "static_terms":
            n2 = self.n**2
            parts = (
                res[:, :n2].reshape(batch, self.n, self.n),
                res[:, n2 : n2 + self.n],
                res[:, n2 + self.n :],
            )
            return tuple(p[0] for p in parts) if single else parts
        return res[0] if single else res

    def mass_matrix(self, q) -> np.ndarray:
        """M(q): q (n,) or (batch, n) → (n, n) or (batch, n, n)."""
        return self._run("mass_matrix", q)

    def gravity(self, q) -> np.ndarray:
        """g(q) = ∂V/∂q: q (n,) or (batch, n) → the same shape [N m or N]."""
        return self._run("gravity", q)

    def coriolis_force(self, q, v) -> np.ndarray:
        """C(q, q̇) q̇: the same shapes as q [N m or N]."""
        return self._run("coriolis_force", q, v)

    def bias(self, q, v) -> np.ndarray:
        """C(q, q̇) q̇ + g(q) [N m or N]."""
        return self._run("bias", q, v)

    def inverse_dynamics(self, q, v, a) -> np.ndarray:
        """τ = M(q) a + C q̇ + g [N m or N]."""
        return self._run("inverse_dynamics", q, v, a)

    def forward_dynamics(self, q, v, tau) -> np.ndarray:
        """q̈ = M(q)⁻¹ (τ − C q̇ − g) [rad/s², m/s²]."""
        return self._run("forward_dynamics", q, v, tau)

    def static_terms(self, q, v) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M, C q̇, g) in one pass: shapes (batch, n, n), (batch, n), (batch, n)."""
        return self._run("static_terms", q, v)

    def coriolis_matrix(self, q, v) -> np.ndarray:
        """C(q, q̇), shape (n, n) or (batch, n, n) [kg m²/s, kg m/s, kg/s]: C q̇ the velocity
        part of the bias, Ṁ − 2C skew; the Christoffel form on a fixed base, Echeandia and
        Wensing's on a free flyer (:func:`bgcrane.rigid.newton_euler.coriolis_matrix`, O(n²))."""
        return self._run("coriolis_matrix", q, v)

    # -- rollouts ---------------------------------------------------------------------------
    def rollout_c_source(self) -> str:
        """C of the RK4 rollout alone (:meth:`c_source` ``('rollout')``): the traced forward
        dynamics as a block, ``blk_forward_dynamics(in, vout, ...)`` (in = q, v, τ − D v), and
        ``rollout(y0, tau, damping, per_step, tau_rows, dt, steps, record, q_hist, v_hist,
        y_end, lo, hi)`` over rows lo..hi; the stages and the update in the order of
        :func:`bgcrane.numerics.integrators.rk4_step` (MuJoCo's ``mj_RungeKutta``). Like the other
        kernels it advances :data:`LANES` rows at once, one vector of lanes per state; each
        row's trajectory is bitwise the scalar loop's.

        On a free flyer, the stages of :meth:`bgcrane.rigid.floating.FloatingModel.rollout`: y =
        (q, v), each stage's rates (dq/dt, q̈) at q with its root quaternion divided by its
        norm (the blocks of :data:`FLOATING_ROLLOUT_BLOCKS`), the quaternion integrated in R⁴
        and divided by its norm after each step."""
        return self.c_source("rollout")

    def _rollout_loop(self) -> str:
        """The ``rollout`` loop of :meth:`rollout_c_source` (calls ``blk_forward_dynamics``)."""
        if self.floating:
            return self._floating_rollout_loop()
        n = self.n
        m = 2 * n
        roll = f"""
static void acc(const bgv *q, const bgv *v, const bgv *u, const double *d, bgv *out)
{{
    bgv in[{3 * n}];
    for (int i = 0; i < {n}; ++i) {{
        in[i] = q[i];
        in[{n} + i] = v[i];
        in[{2 * n} + i] = u[i] - d[i] * v[i];
    }}
    blk_forward_dynamics(in, out, 0, 0, 0);
}}

/* BG_LANES rows at once, each state a vector of lanes (a short last block repeats its last
   row and stores only the real ones). */
void rollout(const double *y0, const double *tau, const double *d, long per_step,
             long tau_rows, double dt, long steps, long record, double *qh, double *vh,
             double *yend, long lo, long hi)
{{
    bgv q[{n}], v[{n}], q2[{n}], v2[{n}], q3[{n}], v3[{n}], q4[{n}], v4[{n}], u[{n}];
    bgv a1[{n}], a2[{n}], a3[{n}], a4[{n}];
    const double half = 0.5 * dt, sixth = dt / 6.0;
    const long rows = record ? steps + 1 : 1;
    for (long b = lo; b < hi; b += BG_LANES) {{
        long r[BG_LANES];
        int real = 0;
        for (int l = 0; l < BG_LANES; ++l) {{
            r[l] = b + l < hi ? b + l : hi - 1;
            real += b + l < hi;
        }}
        for (int i = 0; i < {n}; ++i) {{
            for (int l = 0; l < BG_LANES; ++l) {{
                BG_LANE(q[i], l) = y0[r[l] * {m} + i];
                BG_LANE(v[i], l) = y0[r[l] * {m} + {n} + i];
            }}
        }}
        for (int l = 0; l < real; ++l) {{
            for (int i = 0; i < {n}; ++i) {{
                qh[(b + l) * rows * {n} + i] = BG_LANE(q[i], l);
                vh[(b + l) * rows * {n} + i] = BG_LANE(v[i], l);
            }}
        }}
        for (long s = 0; s < steps; ++s) {{
            for (int l = 0; l < BG_LANES; ++l) {{
                const double *ul = tau + (r[l] * tau_rows + (per_step ? s : 0)) * {n};
                for (int i = 0; i < {n}; ++i) BG_LANE(u[i], l) = ul[i];
            }}
            acc(q, v, u, d, a1);
            for (int i = 0; i < {n}; ++i) {{
                q2[i] = q[i] + half * v[i];
                v2[i] = v[i] + half * a1[i];
            }}
            acc(q2, v2, u, d, a2);
            for (int i = 0; i < {n}; ++i) {{
                q3[i] = q[i] + half * v2[i];
                v3[i] = v[i] + half * a2[i];
            }}
            acc(q3, v3, u, d, a3);
            for (int i = 0; i < {n}; ++i) {{
                q4[i] = q[i] + dt * v3[i];
                v4[i] = v[i] + dt * a3[i];
            }}
            acc(q4, v4, u, d, a4);
            for (int i = 0; i < {n}; ++i) {{
                q[i] = q[i] + sixth * (((v[i] + 2.0 * v2[i]) + 2.0 * v3[i]) + v4[i]);
                v[i] = v[i] + sixth * (((a1[i] + 2.0 * a2[i]) + 2.0 * a3[i]) + a4[i]);
            }}
            if (record) {{
                for (int l = 0; l < real; ++l) {{
                    for (int i = 0; i < {n}; ++i) {{
                        qh[((b + l) * rows + s + 1) * {n} + i] = BG_LANE(q[i], l);
                        vh[((b + l) * rows + s + 1) * {n} + i] = BG_LANE(v[i], l);
                    }}
                }}
            }}
        }}
        for (int l = 0; l < real; ++l) {{
            for (int i = 0; i < {n}; ++i) {{
                yend[(b + l) * {m} + i] = BG_LANE(q[i], l);
                yend[(b + l) * {m} + {n} + i] = BG_LANE(v[i], l);
            }}
        }}
    }}
}}
"""
        return roll.strip("\n")

    def _floating_rollout_loop(self) -> str:
        """A free flyer's ``rollout`` loop (:meth:`rollout_c_source`): the same arguments,
        y0 and y_end (batch, nq + nv), q_hist (batch, rows, nq), v_hist (batch, rows, nv)."""
        nq, n = self.nq, self.n
        m = nq + n
        roll = f"""
/* The rates at (q, v): dq/dt and q̈ at q with its root quaternion divided by its norm. */
static void rates(const bgv *q, const bgv *v, const bgv *u, const double *d, bgv *qd, bgv *vd)
{{
    bgv in[{nq + 2 * n}], unit[{nq}];
    for (int i = 0; i < {nq}; ++i) in[i] = q[i];
    blk_unit_quaternion(in, unit, 0, 0, 0);
    for (int i = 0; i < {nq}; ++i) in[i] = unit[i];
    for (int i = 0; i < {n}; ++i) {{
        in[{nq} + i] = v[i];
        in[{nq + n} + i] = u[i] - d[i] * v[i];
    }}
    blk_configuration_rate(in, qd, 0, 0, 0);
    blk_forward_dynamics(in, vd, 0, 0, 0);
}}

/* BG_LANES rows at once, each state a vector of lanes (a short last block repeats its last
   row and stores only the real ones). */
void rollout(const double *y0, const double *tau, const double *d, long per_step,
             long tau_rows, double dt, long steps, long record, double *qh, double *vh,
             double *yend, long lo, long hi)
{{
    bgv q[{nq}], q2[{nq}], q3[{nq}], q4[{nq}], k1[{nq}], k2[{nq}], k3[{nq}], k4[{nq}];
    bgv v[{n}], v2[{n}], v3[{n}], v4[{n}], a1[{n}], a2[{n}], a3[{n}], a4[{n}], u[{n}];
    bgv in[{nq}];
    const double half = 0.5 * dt, sixth = dt / 6.0;
    const long rows = record ? steps + 1 : 1;
    for (long b = lo; b < hi; b += BG_LANES) {{
        long r[BG_LANES];
        int real = 0;
        for (int l = 0; l < BG_LANES; ++l) {{
            r[l] = b + l < hi ? b + l : hi - 1;
            real += b + l < hi;
        }}
        for (int l = 0; l < BG_LANES; ++l) {{
            for (int i = 0; i < {nq}; ++i) BG_LANE(q[i], l) = y0[r[l] * {m} + i];
            for (int i = 0; i < {n}; ++i) BG_LANE(v[i], l) = y0[r[l] * {m} + {nq} + i];
        }}
        for (int l = 0; l < real; ++l) {{
            for (int i = 0; i < {nq}; ++i) qh[(b + l) * rows * {nq} + i] = BG_LANE(q[i], l);
            for (int i = 0; i < {n}; ++i) vh[(b + l) * rows * {n} + i] = BG_LANE(v[i], l);
        }}
        for (long s = 0; s < steps; ++s) {{
            for (int l = 0; l < BG_LANES; ++l) {{
                const double *ul = tau + (r[l] * tau_rows + (per_step ? s : 0)) * {n};
                for (int i = 0; i < {n}; ++i) BG_LANE(u[i], l) = ul[i];
            }}
            rates(q, v, u, d, k1, a1);
            for (int i = 0; i < {nq}; ++i) q2[i] = q[i] + half * k1[i];
            for (int i = 0; i < {n}; ++i) v2[i] = v[i] + half * a1[i];
            rates(q2, v2, u, d, k2, a2);
            for (int i = 0; i < {nq}; ++i) q3[i] = q[i] + half * k2[i];
            for (int i = 0; i < {n}; ++i) v3[i] = v[i] + half * a2[i];
            rates(q3, v3, u, d, k3, a3);
            for (int i = 0; i < {nq}; ++i) q4[i] = q[i] + dt * k3[i];
            for (int i = 0; i < {n}; ++i) v4[i] = v[i] + dt * a3[i];
            rates(q4, v4, u, d, k4, a4);
            for (int i = 0; i < {nq}; ++i)
                in[i] = q[i] + sixth * (((k1[i] + 2.0 * k2[i]) + 2.0 * k3[i]) + k4[i]);
            for (int i = 0; i < {n}; ++i)
                v[i] = v[i] + sixth * (((a1[i] + 2.0 * a2[i]) + 2.0 * a3[i]) + a4[i]);
            blk_unit_quaternion(in, q, 0, 0, 0);
            if (record) {{
                for (int l = 0; l < real; ++l) {{
                    for (int i = 0; i < {nq}; ++i)
                        qh[((b + l) * rows + s + 1) * {nq} + i] = BG_LANE(q[i], l);
                    for (int i = 0; i < {n}; ++i)
                        vh[((b + l) * rows + s + 1) * {n} + i] = BG_LANE(v[i], l);
                }}
            }}
        }}
        for (int l = 0; l < real; ++l) {{
            for (int i = 0; i < {nq}; ++i) yend[(b + l) * {m} + i] = BG_LANE(q[i], l);
            for (int i = 0; i < {n}; ++i) yend[(b + l) * {m} + {nq} + i] = BG_LANE(v[i], l);
        }}
    }}
}}
"""
        return roll.strip("\n")

    def rollout(
        self,
        q0,
        v0,
        *,
        dt_s: float,
        steps: int,
        tau=None,
        damping_n_m_s=None,
        record: bool = True,
    ) -> dict[str, np.ndarray]:
        """Fixed-step RK4 rollouts of a batch, joint efforts held over each step.

        q̈ = M⁻¹ (τ − D q̇ − C q̇ − g), the stages of :func:`bgcrane.numerics.integrators.rk4_step`.
        On a free flyer, y = (q, v) with dq/dt = :func:`bgcrane.rigid.newton_euler.
        configuration_rate`, the root quaternion integrated in R⁴ and divided by its norm in
        each stage's rates and after each step (:meth:`bgcrane.rigid.floating.FloatingModel.
        rollout`). On the ``c`` backend one compiled loop per batch row (threads over rows);
        otherwise a numpy RK4 over the batch, calling :meth:`forward_dynamics`.

        Args:
            q0, v0: initial states (batch, nq) and (batch, n) [rad, m; rad/s, m/s] (nq = n
                on a fixed base; a free flyer's q and v: :mod:`bgcrane.rigid.floating`).
            dt_s: step [s]. steps: number of steps.
            tau: efforts [N m, N]: None (zero), (batch, n) held throughout, or
                (batch, steps, n), row k held over step k.
            damping_n_m_s: viscous damping (n,) [N m s/rad, N s/m], each velocity's; None:
                zero.
            record: keep every state (else only the first and last).

        Returns:
            dict: ``q`` (batch, steps + 1, nq), ``v`` (batch, steps + 1, n) with ``record``
            (else (batch, 1, ·): the initial state), ``q_end`` (batch, nq), ``v_end``
            (batch, n).

        Raises:
            InputError: shapes, a step not positive, negative damping, or (free flyer) a
                root quaternion off unit norm.
        """
        q0 = np.ascontiguousarray(np.atleast_2d(np.asarray(q0, dtype=float)))
        v0 = np.ascontiguousarray(np.atleast_2d(np.asarray(v0, dtype=float)))
        nq, n = self.nq, self.n
        batch = q0.shape[0]
        if q0.shape != (batch, nq) or v0.shape != (batch, n):
            raise InputError(
                "q0/v0", f"shapes (batch, {nq}) and (batch, {n})", (q0.shape, v0.shape)
            )
        if self.floating:
            check_root_quaternions(q0)
        if not (dt_s > 0 and int(steps) >= 0):
            raise InputError("dt_s/steps", "a positive step and a step count >= 0", (dt_s, steps))
        steps = int(steps)
        if tau is None:
            tau = np.zeros((batch, 1, n))
        tau = np.asarray(tau, dtype=float)
        if tau.shape == (batch, n):
            tau = tau[:, None, :]
        if tau.shape not in ((batch, 1, n), (batch, steps, n)):
            raise InputError("tau", f"None, ({batch}, {n}) or ({batch}, {steps}, {n})", tau.shape)
        per_step = tau.shape[1] == steps and steps > 1
        tau = np.ascontiguousarray(tau)
        d = np.zeros(n) if damping_n_m_s is None else np.asarray(damping_n_m_s, dtype=float)
        if d.shape != (n,) or np.any(d < 0):
            raise InputError("damping_n_m_s", f"{n} values >= 0", d)
        d = np.ascontiguousarray(d)
        rows = steps + 1 if record else 1
        qh, vh = np.empty((batch, rows, nq)), np.empty((batch, rows, n))
        y_end = np.empty((batch, nq + n))
        if self.backend == "c":
            fn = self._rollout_function()
            y0 = np.ascontiguousarray(np.concatenate([q0, v0], axis=1))

            def part(lo, hi):
                fn(
                    y0.ctypes.data, tau.ctypes.data, d.ctypes.data, int(per_step),
                    tau.shape[1], float(dt_s), steps, int(record), qh.ctypes.data,
                    vh.ctypes.data, y_end.ctypes.data, lo, hi,
                )  # fmt: skip

            self._split(batch, part)
        elif self.floating:
            self._floating_numpy_rollout(q0, v0, tau, per_step, d, dt_s, steps, qh, vh, y_end)
        else:
            q, v = q0.copy(), v0.copy()
            qh[:, 0], vh[:, 0] = q, v
            half, sixth = 0.5 * dt_s, dt_s / 6.0
            for k in range(steps):
                u = tau[:, k if per_step else 0]

                def acc(qs, vs, u=u):
                    return self.forward_dynamics(qs, vs, u - d * vs)

                a1 = acc(q, v)
                q2, v2 = q + half * v, v + half * a1
                a2 = acc(q2, v2)
                q3, v3 = q + half * v2, v + half * a2
                a3 = acc(q3, v3)
                q4, v4 = q + dt_s * v3, v + dt_s * a3
                a4 = acc(q4, v4)
                q = q + sixth * (((v + 2.0 * v2) + 2.0 * v3) + v4)
                v = v + sixth * (((a1 + 2.0 * a2) + 2.0 * a3) + a4)
                if record:
                    qh[:, k + 1], vh[:, k + 1] = q, v
            y_end[:, :n], y_end[:, n:] = q, v
        return {"q": qh, "v": vh, "q_end": y_end[:, :nq], "v_end": y_end[:, nq:]}

    def _columns(self, name: str, q, v=None) -> np.ndarray:
        """Block ``name`` of :meth:`_evaluate` on numpy columns of the batch, (batch, k)."""
        cols = [q[:, i] for i in range(q.shape[1])]
        vcols = cols if v is None else [v[:, i] for i in range(v.shape[1])]
        vals = self._evaluate(name, cols, vcols, vcols, np)
        return np.stack([np.broadcast_to(x, (q.shape[0],)) for x in vals], axis=1)

    def _floating_numpy_rollout(self, q0, v0, tau, per_step, d, dt_s, steps, qh, vh, y_end):
        """A free flyer's RK4 of :meth:`rollout` on numpy arrays (the C loop's stages)."""
        nq = self.nq
        q, v = q0.copy(), v0.copy()
        qh[:, 0], vh[:, 0] = q, v
        half, sixth = 0.5 * dt_s, dt_s / 6.0
        for k in range(steps):
            u = tau[:, k if per_step else 0]

            def rates(qs, vs, u=u):
                unit = self._columns("unit_quaternion", qs)
                qd = self._columns("configuration_rate", unit, vs)
                return qd, self._run("forward_dynamics", unit, vs, u - d * vs, checked=True)

            k1, a1 = rates(q, v)
            k2, a2 = rates(q + half * k1, v + half * a1)
            k3, a3 = rates(q + half * k2, v + half * a2)
            k4, a4 = rates(q + dt_s * k3, v + dt_s * a3)
            q = self._columns("unit_quaternion", q + sixth * (((k1 + 2.0 * k2) + 2.0 * k3) + k4))
            v = v + sixth * (((a1 + 2.0 * a2) + 2.0 * a3) + a4)
            if qh.shape[1] > 1:
                qh[:, k + 1], vh[:, k + 1] = q, v
        y_end[:, :nq], y_end[:, nq:] = q, v

    def _rollout_function(self):
        self._c_libraries(["rollout"])
        return self._compiled["rollout"]

    def _split(self, batch: int, part, most: int | None = None) -> None:
        """Run ``part(lo, hi)`` over row ranges of the batch on the threads (at most
        ``most`` ranges)."""
        chunks = min(self.threads, batch, most or batch)
        if chunks <= 1:
            part(0, batch)
            return
        if self._pool is None or self._pool_pid != os.getpid():
            # a pool made before a fork has no threads in the child: a new one there
            self._pool = ThreadPoolExecutor(self.threads)
            self._pool_pid = os.getpid()
        cuts = np.linspace(0, batch, chunks + 1).astype(int)
        for job in [
            self._pool.submit(part, int(lo), int(hi)) for lo, hi in itertools.pairwise(cuts)
        ]:
            job.result()


#: A joint frame's rotation entry this close to 0 or ±1 [unitless] is taken as exactly that:
#: a URDF's quarter-turn rpy gives cos(π/2) = 6.1e-17, not 0, and only an exact 0 or 1 lets
#: the generated code drop the product. The change to any result is below 1e-15 relative.
SNAP = 1e-15


def _snapped(link):

    def snap(x: float) -> float:
        for c in (0.0, 1.0, -1.0):
            if abs(x - c) <= SNAP:
                return c
        return x

    rot = tuple(tuple(snap(x) for x in row) for row in link.rotation)
    return dataclasses.replace(link, rotation=rot, axis=tuple(snap(x) for x in link.axis))


_C_PRELUDE = f"""#define _GNU_SOURCE
#include <math.h>
#if !defined(BG_LANES)
#define BG_LANES {LANES}
#endif
#if BG_LANES > 1 && (defined(__GNUC__) || defined(__clang__))
typedef double bgv __attribute__((vector_size(8 * BG_LANES)));
#define BG_LANE(x, l) ((x)[l])
#else
#undef BG_LANES
#define BG_LANES 1
typedef double bgv;
#define BG_LANE(x, l) (x)
#endif
/* One vector from the rows r[0..BG_LANES-1] of a row-major array of width w, entry i. */
#if BG_LANES == 1
#define BG_ROWS(a, w, i) (a)[r[0] * (w) + (i)]
#elif BG_LANES == 2
#define BG_ROWS(a, w, i) (bgv){{(a)[r[0] * (w) + (i)], (a)[r[1] * (w) + (i)]}}
#elif BG_LANES == 4
#define BG_ROWS(a, w, i) (bgv){{(a)[r[0] * (w) + (i)], (a)[r[1] * (w) + (i)], \
                               (a)[r[2] * (w) + (i)], (a)[r[3] * (w) + (i)]}}
#else
#define BG_ROWS(a, w, i) (bgv){{(a)[r[0] * (w) + (i)], (a)[r[1] * (w) + (i)], \
                               (a)[r[2] * (w) + (i)], (a)[r[3] * (w) + (i)], \
                               (a)[r[4] * (w) + (i)], (a)[r[5] * (w) + (i)], \
                               (a)[r[6] * (w) + (i)], (a)[r[7] * (w) + (i)]}}
#endif
#if defined(__GNUC__) || defined(__clang__)
#define BG_NOINLINE __attribute__((noinline))
#else
#define BG_NOINLINE
#endif
#if BG_LANES == 4 && defined(__AVX2__) && defined(BG_MVEC)
/* glibc's vector math library (libmvec): cos and sin of 4 lanes in one call, ~8x faster
   than 4 scalar sincos calls here; within 4 ulp (glibc's manual), measured <= 2 ulp. */
bgv _ZGVdN4v_sin(bgv); /* libmvec's AVX2 entry points (the vector ABI's names); */
bgv _ZGVdN4v_cos(bgv); /* declared here: <immintrin.h> costs 0.5 s of compile time */
#define BG_SIN(y, x) y = _ZGVdN4v_sin(x)
#define BG_COS(y, x) y = _ZGVdN4v_cos(x)
#define BG_SINCOS(x, s, c) do {{ BG_SIN(s, x); BG_COS(c, x); }} while (0)
#else
#define BG_SIN(y, x) for (int l = 0; l < BG_LANES; ++l) BG_LANE(y, l) = sin(BG_LANE(x, l))
#define BG_COS(y, x) for (int l = 0; l < BG_LANES; ++l) BG_LANE(y, l) = cos(BG_LANE(x, l))
#define BG_SINCOS(x, s, c) \\
    for (int l = 0; l < BG_LANES; ++l) sincos(BG_LANE(x, l), &BG_LANE(s, l), &BG_LANE(c, l))
#endif"""

_CALL = re.compile(r"\b(np\.)?(sin|cos|tan|sqrt|_maximum|_minimum)\(")


def _c_body(lines: list[str]) -> list[str]:
    """The traced lines as C statements on lane vectors (``const bgv tN = ...;``); a line
    with a call goes lane by lane, and each joint angle's cos and sin are taken together at
    the first line that needs either (``BG_SINCOS``: libmvec's vector cos and sin when the
    library links, :func:`bgcrane.numerics.compiler.c_flags`, else glibc's ``sincos`` lane by lane,
    the same polynomial as its cos and sin at about half their joint cost)."""
    pair = re.compile(r"^np\.(cos|sin)\((q\d+)\)$")
    wanted = {}
    for line in lines:
        target, expr = line.split(" = ", 1)
        m = pair.match(expr)
        if m:
            wanted.setdefault(m.group(2), {})[m.group(1)] = target
    out, done = [], set()
    lane = "        for (int l = 0; l < BG_LANES; ++l) "
    for line in lines:
        target, expr = line.split(" = ", 1)
        m = pair.match(expr)
        if m and m.group(2) in wanted and len(wanted[m.group(2)]) == 2:
            q = m.group(2)
            if q not in done:
                done.add(q)
                s, c = wanted[q]["sin"], wanted[q]["cos"]
                out.append(f"        bgv {s}, {c};")
                out.append(f"        BG_SINCOS({q}, {s}, {c});")
            continue
        if m:
            out.append(f"        bgv {target};")
            out.append(f"        BG_{m.group(1).upper()}({target}, {m.group(2)});")
            continue
        if _CALL.search(expr) or " if " in expr:
            lanes = re.sub(r"\b([qvxt]\d+)\b", r"BG_LANE(\1, l)", _c_expr(expr))
            out.append(f"        bgv {target};")
            out.append(f"{lane}BG_LANE({target}, l) = {lanes};")
            continue
        out.append(f"        const bgv {target} = {_c_expr(expr)};")
    return out


def _tokens(line: str) -> list[str]:
    out, word = [], []
    for ch in line:
        if ch.isalnum() or ch == "_":
            word.append(ch)
        else:
            if word:
                out.append("".join(word))
            word = []
    if word:
        out.append("".join(word))
    return out
