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
* ``gravity_torque(q)`` g(q) (batch, n) [N m or N], so that M q̈ + C q̇ + g = τ;
* ``coriolis_force(q, v)`` C(q, q̇) q̇ (batch, n);
* ``nonlinear_effects(q, v)`` C q̇ + g (batch, n);
* ``inverse_dynamics(q, v, a)`` τ = M a + C q̇ + g (batch, n);
* ``forward_dynamics(q, v, tau)`` q̈ = M⁻¹ (τ − C q̇ − g) (batch, n);
* ``static_terms(q, v)`` (M, C q̇, g) in one pass (the joint frames and their sines shared),
  as :func:`bgcrane.crane.static_terms.crane_static_terms` gives them for the crane;
* ``coriolis_matrix(q, v)`` C(q, q̇) (batch, n, n): Christoffel's on a fixed base,
  Echeandia and Wensing's on a free flyer (:func:`bgcrane.rigid.joint_space.coriolis_matrix`,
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
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from bgcrane.errors import InputError
from bgcrane.numerics.compiler import build_c_library, c_compiler
from bgcrane.numerics.numba_jit import compile_module, resolve_backend
from bgcrane.numerics.spatial import check_root_quaternions
from bgcrane.rigid.joint_space import coriolis_matrix, mass_matrix, solve_mass_matrix
from bgcrane.rigid.kernel_rollout import KernelRollout
from bgcrane.rigid.kernel_source import FUNCTIONS, LANES, KernelSource
from bgcrane.rigid.newton_euler import (
    bias,
    configuration_rate,
    floating_inverse_dynamics,
    floating_parents,
    link_constants,
    quaternion_rotation,
    root_link,
    unit_quaternion,
)

__all__ = ["C_LIBRARIES", "ModelKernels"]

#: The kernels whose result is an (n, n) matrix per row of the batch (the others give n
#: values; ``static_terms`` gives n² + 2n).
MATRICES = ("mass_matrix", "coriolis_matrix")

_SIGNATURE = "void(f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1])"

#: The C backend's libraries: each a group of kernels compiled as one translation unit (one
#: compiler process each, in parallel). Two groups of about equal size for two cores, and no
#: traced body in two of them: ``static_terms`` calls the blocks of ``mass_matrix``,
#: ``coriolis_force`` and ``gravity_torque``, and ``rollout`` the block of ``forward_dynamics``, in
#: the same library (:data:`bgcrane.rigid.kernel_source.C_BLOCKS`). A call compiles the
#: library of its kernel. The Coriolis matrix, two thirds the size of either (it shares no
#: block), is a third, so that :meth:`bgcrane.rigid.model.Model.coriolis_matrix` compiles it
#: alone.
C_LIBRARIES = (
    ("mass_matrix", "gravity_torque", "coriolis_force", "nonlinear_effects", "static_terms"),
    ("inverse_dynamics", "forward_dynamics", "rollout"),
    ("coriolis_matrix",),
)


class ModelKernels(KernelSource, KernelRollout):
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
        if name == "gravity_torque":
            return bias(links, joints, [0.0] * n, zero3, zero3, self._accel0, None, parents)
        if name == "coriolis_force":
            return bias(links, joints, list(v), zero3, zero3, zero3, None, parents)
        if name == "nonlinear_effects":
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
        if name == "gravity_torque":
            return rnea(zero, None, grav)
        if name == "coriolis_force":
            return rnea(list(v), None, None)
        if name == "nonlinear_effects":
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

    def gravity_torque(self, q) -> np.ndarray:
        """g(q) = ∂V/∂q: q (n,) or (batch, n) → the same shape [N m or N]."""
        return self._run("gravity_torque", q)

    def coriolis_force(self, q, v) -> np.ndarray:
        """C(q, q̇) q̇: the same shapes as q [N m or N]."""
        return self._run("coriolis_force", q, v)

    def nonlinear_effects(self, q, v) -> np.ndarray:
        """C(q, q̇) q̇ + g(q) [N m or N]."""
        return self._run("nonlinear_effects", q, v)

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
        Wensing's on a free flyer (:func:`bgcrane.rigid.joint_space.coriolis_matrix`, O(n²))."""
        return self._run("coriolis_matrix", q, v)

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
