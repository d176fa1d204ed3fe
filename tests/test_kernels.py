"""Generated kernels of any robot file (bgcrane.rigid.kernels) against the reference path.

The kernels run Newton-Euler on the tree, the composite-rigid-body algorithm and the sparse
Lᵀ D L solve (bgcrane.rigid.newton_euler) traced for one model; the reference is Model's batched
spatial algebra, which the harness checks against Pinocchio (tests/test_static_pinocchio.py,
test_robot_corpus.py). Different algorithms, so the agreement is round-off.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

import bgcrane
from bgcrane.errors import InputError
from bgcrane.numerics.compiler import c_compiler
from bgcrane.rigid.kernel_source import FUNCTIONS
from bgcrane.rigid.kernels import C_LIBRARIES, ModelKernels

from .chains import random_chain_urdf

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

ROBOTS = Path(__file__).parent / "data" / "robots"

#: Relative to the reference's largest entry over the batch. M, g, C q̇ and τ: sums of
#: products in another order, measured ≤ 1.04e-15 on these models; ×100. q̈ = M⁻¹(τ − b)
#: carries M's condition number: measured 5.0e-14 (the Z1), 8.1e-15 on the random trees; ×100.
RTOL = {"static": 1.1e-13, "forward_dynamics": 5.1e-12}
#: C(q, q̇) by joint_space.coriolis_matrix (composites carried up) against the reference's
#: Christoffel symbols of ∂M/∂q: measured ≤ 1.7e-15 of the largest entry (random tree 7, C
#: backend; ≤ 6.4e-16 on the free flyers); ×100.
RTOL["coriolis_matrix"] = 1.7e-13
#: Its identities: C q̇ against the Newton-Euler bias kernel, measured ≤ 9.1e-16 of the
#: largest entry; Ṁ − 2C + (Ṁ − 2C)ᵀ (Ṁ = Σ_k ∂M/∂q_k q̇_k of the reference), ≤ 5.0e-15 of
#: Ṁ's largest entry (random tree 7); ×100.
CORIOLIS_IDENTITY_RTOL = {"C q̇": 9.1e-14, "Ṁ − 2C skew": 5.0e-13}

#: The 4-lane C code's cos and sin (libmvec, within 4 ulp by glibc's manual) against
#: glibc's sincos: relative to the largest entry, measured 9.8e-16 over every kernel and a
#: 40-step rollout of a random 9-joint tree; ×100.
LANES_RTOL = 1e-13

NO_CC = pytest.mark.skipif(c_compiler() is None, reason="no C compiler")


@pytest.mark.skipif(
    os.environ.get("CI") != "true", reason="outside CI a missing compiler skips the C cases only"
)
def test_ci_has_a_c_compiler():
    """The C kernels' tests skip without a compiler; in CI they must run, so CI fails here
    (and does not pass on skipped C cases) if the compiler is missing."""
    assert c_compiler() is not None, "CI must compile the C kernels: install a C compiler (cc)"


BACKENDS = ["numpy", pytest.param("c", marks=NO_CC)]


def _models(tmp_path_factory):
    folder = tmp_path_factory.mktemp("kernel_models")
    out = {
        "crane": bgcrane.load("crane"),
        "ur5": bgcrane.load(ROBOTS / "ur5_robot.urdf"),
        "z1": bgcrane.load(ROBOTS / "z1.urdf"),
        "panda (tree: fingers)": bgcrane.load(ROBOTS / "panda.urdf"),
    }
    for k, (dof, tree) in enumerate(((5, False), (7, True), (9, True))):
        text, tip = random_chain_urdf(np.random.default_rng(77 + k), dof, tree=tree)
        path = folder / f"random_{k}.urdf"
        path.write_text(text)
        out[f"random {'tree' if tree else 'chain'} {dof}"] = bgcrane.load(path, tip_frame=tip)
    for model in out.values():
        model.fast = False  # the reference path, whatever the batch
    return out


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    return _models(tmp_path_factory)


def _states(model, batch=64, seed=3):
    rng = np.random.default_rng(seed)
    n = model.dof
    return (rng.uniform(-2.0, 2.0, (batch, n)) for _ in range(3))


def _reference(model, name, q, v, x):
    if name == "mass_matrix":
        return model.mass_matrix(q)
    if name == "gravity_torque":
        return model.gravity_torque(q)
    if name == "coriolis_matrix":
        return model.coriolis_matrix(q, v)
    c = np.einsum("bij,bj->bi", model.coriolis_matrix(q, v), v)
    if name == "coriolis_force":
        return c
    if name == "nonlinear_effects":
        return c + model.gravity_torque(q)
    if name == "inverse_dynamics":
        return model.inverse_dynamics(q, v, x)
    return model.forward_dynamics(q, v, x)


def _error(got, ref):
    return float(np.max(np.abs(got - ref)) / np.max(np.abs(ref)))


@pytest.mark.parametrize("backend", BACKENDS)
def test_kernels_equal_the_reference_on_chains_and_trees(models, backend):
    """Every kernel on every model (the crane, UR5, the 7-joint Z1, the panda with its two
    fingers, random chains and trees with prismatic joints and full inertias) equals the
    reference path over a batch of 64 states."""
    for label, model in models.items():
        k = ModelKernels(model, backend=backend)
        assert k.backend == backend
        q, v, x = _states(model)
        for name, reads in FUNCTIONS.items():
            if name == "static_terms":
                continue  # below, part by part
            args = {"q": q, "v": v, "x": x}
            got = getattr(k, name)(*(args[r] for r in reads))
            err = _error(got, _reference(model, name, q, v, x))
            tol = RTOL.get(name, RTOL["static"])
            assert err <= tol, f"{label} {backend} {name}: {err:.2e}"


@pytest.mark.parametrize("backend", BACKENDS)
def test_static_terms_in_one_pass_and_the_crane_fast_path(models, backend):
    """static_terms gives M, C q̇, g as the separate kernels do, on a tree; on the crane it
    equals the seed's closed form (closed_form.crane_dynamics, derived by Lagrange apart
    from the Newton-Euler source) to 1e-13 relative, and so does bgcrane.crane.rollout's
    crane_static_terms, which runs these kernels for the chain of the crane's parameters
    (closed_form.crane_chain)."""
    from bgcrane.crane import static_terms as fast
    from bgcrane.rigid import closed_form

    for label in ("panda (tree: fingers)", "crane"):
        model = models[label]
        k = ModelKernels(model, backend=backend)
        q, v, _ = _states(model)
        m, cv, g = k.static_terms(q, v)
        assert _error(m, k.mass_matrix(q)) <= 1e-15
        assert (
            _error(cv, k.coriolis_force(q, v)) <= 1e-15 and _error(g, k.gravity_torque(q)) <= 1e-15
        )
    params = closed_form.crane_params(model.chain)
    ref = closed_form.crane_dynamics(params, q, v)
    terms = fast.crane_static_terms(params, q, v)
    for ours, theirs in ((m, ref.M), (cv, np.einsum("bij,bj->bi", ref.C, v)), (g, ref.g)):
        assert _error(ours, theirs) <= 1e-13
    for ours, theirs in ((terms.M, m), (terms.Cv, cv), (terms.g, g)):
        assert _error(ours, theirs) <= 1e-13
    assert closed_form.crane_params(closed_form.crane_chain(params)) == params


def test_numpy_and_compiled_kernels_are_the_same_arithmetic(models):
    """The numpy path evaluates the traced operations in the traced order: the C kernels
    (IEEE, no fused multiply-adds) agree with it to the libm's last bit in cos/sin."""
    if c_compiler() is None:
        pytest.skip("no C compiler")
    model = models["panda (tree: fingers)"]
    q, v, x = _states(model, batch=200)
    a, b = ModelKernels(model, backend="numpy"), ModelKernels(model, backend="c")
    for name in ("mass_matrix", "nonlinear_effects", "forward_dynamics"):
        args = (
            (q,) if name == "mass_matrix" else (q, v) if name == "nonlinear_effects" else (q, v, x)
        )
        ref = getattr(a, name)(*args)
        assert _error(getattr(b, name)(*args), ref) <= 1e-14


def test_numba_kernels_equal_the_numpy_ones():
    """The numba backend (the same traced body in a numba loop) on the crane."""
    pytest.importorskip("numba")
    model = bgcrane.load("crane")
    q, v, x = _states(model)
    ref = ModelKernels(model, backend="numpy")
    k = ModelKernels(model, backend="numba")
    for name in ("mass_matrix", "inverse_dynamics", "forward_dynamics"):
        args = (q,) if name == "mass_matrix" else (q, v, x)
        assert _error(getattr(k, name)(*args), getattr(ref, name)(*args)) <= 1e-14


def test_kernels_split_a_batch_over_threads_without_changing_it(models):
    """A batch large enough to be split over threads gives the rows a single call gives."""
    model = models["ur5"]
    backend = "c" if c_compiler() is not None else "numpy"
    q, v, x = _states(model, batch=5000, seed=9)
    one = ModelKernels(model, backend=backend, threads=1).forward_dynamics(q, v, x)
    many = ModelKernels(model, backend=backend, threads=4).forward_dynamics(q, v, x)
    assert np.array_equal(one, many)


def test_single_states_and_bad_inputs(models):
    """One state in, one out (shapes (n,), (n, n)); a wrong width or mismatched batches are
    named errors."""
    model = models["crane"]
    k = ModelKernels(model, backend="numpy")
    q = np.array([0.3, 0.5, -1.0])
    assert k.mass_matrix(q).shape == (3, 3) and k.gravity_torque(q).shape == (3,)
    assert _error(k.mass_matrix(q), model.mass_matrix(q)) <= RTOL["static"]
    with pytest.raises(InputError, match="q"):
        k.mass_matrix(np.zeros((4, 2)))
    with pytest.raises(InputError, match="batch"):
        k.nonlinear_effects(np.zeros((4, 3)), np.zeros((5, 3)))
    with pytest.raises(InputError, match="backend"):
        ModelKernels(model, backend="fortran")


def _efforts(model, q0, steps, seed):
    """Each joint's gravity load at q0 times a random 0.5-1.5 per step, (batch, steps, n)."""
    rng = np.random.default_rng(seed)
    shape = (len(q0), steps, len(q0[0]))
    return model.gravity_torque(q0)[:, None, :] * rng.uniform(0.5, 1.5, shape)


def _damping(model):
    """Joint damping with a decay rate of 2 /s at the home pose, d_i = 2 M_ii(0): a fixed
    value would make a light wrist joint stiff (d/J ≫ 1/dt) and RK4 unstable."""
    return 2.0 * np.diag(model.mass_matrix(np.zeros(model.dof)))


@pytest.mark.parametrize("label", ["z1", "panda (tree: fingers)"])
def test_rollout_equals_the_native_integrator(models, label):
    """RK4 with damping and efforts held per step (0.3 s at 1 ms) equals
    bgcrane.numerics.integrators.integrate on ChainSystem (the reference path's forward dynamics,
    the same stages) to round-off: measured 9.4e-16 rad (Z1), 3.1e-15 (panda); ×100."""
    from bgcrane.numerics.integrators import integrate
    from bgcrane.rigid.chain_system import ChainSystem

    model = models[label]
    backend = "c" if c_compiler() is not None else "numpy"
    n, steps = model.dof, 300
    rng = np.random.default_rng(5)
    q0, v0 = rng.uniform(-1.0, 1.0, (2, n)), rng.uniform(-1.0, 1.0, (2, n))
    tau = _efforts(model, q0, steps, 6)
    damping = _damping(model)
    out = ModelKernels(model, backend=backend).rollout(
        q0, v0, dt_s=1e-3, duration_s=steps * 1e-3, u=tau, damping_n_m_s=damping
    )
    system = ChainSystem(
        model, damping_n_m_s=damping, actuated_joints=list(model.joint_names), dynamics="model"
    )
    for b in range(2):
        ref = integrate(
            system, q0[b], v0[b], dt_s=1e-3, duration_s=steps * 1e-3, method="rk4",
            controller=lambda t, q, v, b=b: tau[b, min(round(t / 1e-3), steps - 1)],
        )  # fmt: skip
        assert ref.q.shape == out["q"][b].shape
        moved = np.max(np.abs(ref.q - ref.q[0]))
        assert moved > 0.05
        assert np.max(np.abs(out["q"][b] - ref.q)) <= 3.1e-13


def test_rollout_equals_mujoco_on_its_import_of_the_urdf(models):
    """The compiled rollout of UR5 and of the panda tree against mujoco.rollout on MuJoCo's
    import of the same URDF (RK4, 1 ms, damping, efforts as qfrc_applied, 0.5 s): every
    state to round-off (measured 1.1e-15 and 4.7e-15 rad; ×100)."""
    import mujoco
    from mujoco import rollout as mj_rollout

    from validate.engines.urdf_mujoco import rollout_model

    backend = "c" if c_compiler() is not None else "numpy"
    for label in ("ur5", "panda (tree: fingers)"):
        model = models[label]
        n, steps, batch = model.dof, 500, 8
        rng = np.random.default_rng(11)
        q0, v0 = rng.uniform(-1.0, 1.0, (batch, n)), rng.uniform(-1.0, 1.0, (batch, n))
        tau = _efforts(model, q0, steps, 12)
        damping = _damping(model)
        ours = ModelKernels(model, backend=backend).rollout(
            q0, v0, dt_s=1e-3, duration_s=steps * 1e-3, u=tau, damping_n_m_s=damping
        )
        mj = rollout_model(model, 1e-3, damping)
        spec = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
        data = mujoco.MjData(mj)
        states = np.zeros((batch, mujoco.mj_stateSize(mj, spec)))
        for b in range(batch):
            data.qpos[:], data.qvel[:] = q0[b], v0[b]
            mujoco.mj_getState(mj, data, states[b], spec)
        state, _ = mj_rollout.rollout(
            mj, data, states, tau, control_spec=int(mujoco.mjtState.mjSTATE_QFRC_APPLIED)
        )
        gap = np.max(np.abs(ours["q"][:, 1:] - state[:, :, 1 : 1 + n]))
        assert np.max(np.abs(ours["q"][:, -1] - q0)) > 0.05  # it moved
        assert gap <= 4.7e-13, f"{label}: {gap:.2e}"


def test_numpy_rollout_equals_the_compiled_one():
    """The numpy RK4 over the batch and the compiled loop: the same stages, to round-off."""
    if c_compiler() is None:
        pytest.skip("no C compiler")
    model = bgcrane.load("crane")
    rng = np.random.default_rng(2)
    q0, v0 = rng.uniform(-1.0, 1.0, (3, 3)), rng.uniform(-1.0, 1.0, (3, 3))
    kw = {"dt_s": 1e-3, "duration_s": 0.05, "u": _efforts(model, q0, 50, 3)}
    a = ModelKernels(model, backend="numpy").rollout(q0, v0, **kw)
    b = ModelKernels(model, backend="c").rollout(q0, v0, **kw)
    assert np.max(np.abs(a["q"] - b["q"])) <= 1e-14
    with pytest.raises(InputError, match=r"^u: "):
        ModelKernels(model, backend="numpy").rollout(
            q0, v0, dt_s=1e-3, duration_s=5e-3, u=np.ones(3)
        )
    with pytest.raises(InputError, match="duration_s"):  # not a whole number of steps
        ModelKernels(model, backend="numpy").rollout(q0, v0, dt_s=1e-3, duration_s=5.5e-3)


@NO_CC
def test_lanes_are_bitwise_the_scalar_loop(models):
    """The C kernels and the rollout compute several rows per pass as vectors of lanes (IEEE
    in every lane, no fused multiply-adds). With the same cos and sin (glibc's sincos lane by
    lane: ``lanes=2``) each row's result is bitwise the scalar code's (``lanes=1``),
    including the short last block (13 rows on 2 threads: blocks of 2, 2, 2 and 1 real row).
    The default 4 lanes take cos and sin from libmvec where it links (``-DBG_MVEC``), within
    a few ulp of sincos: measured 9.8e-16 relative on every kernel and over the 40 steps."""
    model = models["random tree 9"]
    q, v, x = _states(model, batch=13, seed=5)
    kerns = {
        lanes: ModelKernels(model, backend="c", threads=2, lanes=lanes) for lanes in (1, 2, 4, 8)
    }
    assert "vector_size" in kerns[2].c_source("nonlinear_effects") and kerns[4].lanes == 4
    tau = 0.1 * x[:, None, :] * np.arange(1, 41)[None, :, None] / 40
    d = np.linspace(0.1, 0.9, model.dof)
    args = {"q": q, "v": v, "x": x}
    worst = 0.0
    for name, reads in FUNCTIONS.items():
        got = {lanes: getattr(k, name)(*(args[r] for r in reads)) for lanes, k in kerns.items()}
        for lanes in (2, 4, 8):
            pairs = (
                zip(got[lanes], got[1], strict=True)
                if name == "static_terms"
                else ((got[lanes], got[1]),)
            )
            for a, b in pairs:
                if lanes != 4:
                    assert np.array_equal(a, b), name
                else:
                    worst = max(worst, _error(a, b))
    runs = {
        lanes: k.rollout(q, v, dt_s=1e-3, duration_s=0.04, u=tau, damping_n_m_s=d)
        for lanes, k in kerns.items()
    }
    for key in ("q", "v", "q_end", "v_end"):
        assert np.array_equal(runs[2][key], runs[1][key]), key
        assert np.array_equal(runs[8][key], runs[1][key]), key
        worst = max(worst, _error(runs[4][key], runs[1][key]))
    assert worst <= LANES_RTOL
    assert np.all(np.isfinite(runs[4]["q"])) and not np.array_equal(runs[4]["q"][:, -1], q)
    with pytest.raises(InputError, match="lanes"):
        ModelKernels(model, lanes=3)


@NO_CC
def test_each_traced_body_is_compiled_once(models):
    """The C libraries (C_LIBRARIES) hold each traced body once: static_terms calls the
    blocks of mass_matrix, coriolis_force and gravity, the rollout that of forward_dynamics,
    and their results are bitwise those kernels' (the same blocks), in the order
    static_terms promises (M, C q̇, g)."""
    model = models["random tree 9"]
    kern = ModelKernels(model, backend="c", threads=1)
    sources = [kern.c_source(group) for group in C_LIBRARIES]
    defined = [
        line.split("blk_", 1)[1].split("(", 1)[0]
        for src in sources
        for line in src.splitlines()
        if line.startswith("static BG_NOINLINE void blk_")
    ]
    assert sorted(defined) == sorted(set(defined)) and set(defined) <= set(FUNCTIONS)
    assert {f for group in C_LIBRARIES for f in group} == {*FUNCTIONS, "rollout"}
    q, v, _ = _states(model, batch=9, seed=4)
    M, cv, g = kern.static_terms(q, v)
    assert np.array_equal(M, kern.mass_matrix(q))
    assert np.array_equal(cv, kern.coriolis_force(q, v))
    assert np.array_equal(g, kern.gravity_torque(q))
    assert len(kern.compiled) == len(C_LIBRARIES[0])  # one library built, all of its kernels
    assert kern.rollout_c_source().count("static BG_NOINLINE void blk_") == 1


@NO_CC
def test_model_runs_the_kernels_on_large_batches():
    """bgcrane.load(path)'s batched M, C, g, C q̇ + g, τ and q̈ run the compiled kernels from
    KERNEL_BATCH states on, equal to the reference path (fast = False) within the kernels'
    tolerance; smaller batches stay on the reference path; a changed gravity rebuilds them."""
    from bgcrane.rigid.model import KERNEL_BATCH

    model = bgcrane.load(ROBOTS / "panda.urdf")
    ref = bgcrane.load(ROBOTS / "panda.urdf")
    ref.fast = False
    q, v, x = _states(model, batch=KERNEL_BATCH, seed=11)
    calls = {
        "mass_matrix": (q,),
        "coriolis_matrix": (q, v),
        "gravity_torque": (q,),
        "nonlinear_effects": (q, v),
        "inverse_dynamics": (q, v, x),
        "forward_dynamics": (q, v, x),
    }
    model.mass_matrix(q[:10])
    model.coriolis_matrix(q[:10], v[:10])
    assert model.kernels().compiled == ()  # a small batch: the reference path
    for method, args in calls.items():
        tol = RTOL.get(method, RTOL["static"])
        err = _error(getattr(model, method)(*args), getattr(ref, method)(*args))
        assert err <= tol, f"{method}: {err:.2e}"
    assert set(model.kernels().compiled) >= {
        "mass_matrix", "coriolis_matrix", "gravity_torque", "nonlinear_effects", "inverse_dynamics",
        "forward_dynamics",
    }  # fmt: skip
    model.gravity_m_s2 = ref.gravity_m_s2 = np.array([0.0, -3.0, -1.62])
    assert _error(model.gravity_torque(q), ref.gravity_torque(q)) <= RTOL["static"]


def _floating_states(model, batch, seed):
    rng = np.random.default_rng(seed)
    q = np.tile(model.neutral(), (batch, 1))
    q[:, :3] = rng.normal(size=(batch, 3))
    quat = rng.normal(size=(batch, 4))
    q[:, 3:7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    q[:, 7:] = rng.uniform(-2.0, 2.0, (batch, model.chain.dof))
    return q, rng.normal(size=(batch, model.nv)), rng.normal(size=(batch, model.nv))


@pytest.mark.parametrize("backend", BACKENDS)
def test_floating_base_kernels_equal_the_reference(tmp_path, backend):
    """On a free-flyer root (q = (position, quaternion x y z w, joints), v = (v, ω) in root
    axes then the joint rates: Pinocchio's), every kernel equals FloatingModel's spatial
    algebra (itself checked against Pinocchio, tests/test_floating.py) on the panda tree, the
    solo12 quadruped and a random tree with prismatic joints; relative to the largest entry,
    measured ≤ 8.7e-16 (q̈:
    1.1e-13, M's condition; C: RTOL["coriolis_matrix"]); a quaternion that is not unit is
    refused."""
    text, tip = random_chain_urdf(np.random.default_rng(91), 6, tree=True)
    path = tmp_path / "random_tree.urdf"
    path.write_text(text)
    robots = {
        "panda": bgcrane.load(ROBOTS / "panda.urdf", floating=True),
        "solo12 (legged)": bgcrane.load(ROBOTS / "solo12.urdf", floating=True),
        "random tree": bgcrane.load(path, tip_frame=tip, floating=True),
    }
    for label, model in robots.items():
        model.fast = False
        k = ModelKernels(model, backend=backend)
        assert (k.nq, k.n) == (model.nq, model.nv)
        q, v, x = _floating_states(model, 37, 4)
        cv = np.einsum("bij,bj->bi", model.coriolis_matrix(q, v), v)
        pairs = {
            "mass_matrix": (k.mass_matrix(q), model.mass_matrix(q)),
            "gravity_torque": (k.gravity_torque(q), model.gravity_torque(q)),
            "coriolis_force": (k.coriolis_force(q, v), cv),
            "nonlinear_effects": (k.nonlinear_effects(q, v), model.nonlinear_effects(q, v)),
            "inverse_dynamics": (k.inverse_dynamics(q, v, x), model.inverse_dynamics(q, v, x)),
            "forward_dynamics": (k.forward_dynamics(q, v, x), model.forward_dynamics(q, v, x)),
            "coriolis_matrix": (k.coriolis_matrix(q, v), model.coriolis_matrix(q, v)),
        }
        for name, (got, want) in pairs.items():
            err = _error(got, want)
            assert err <= RTOL.get(name, RTOL["static"]), f"{label} {backend} {name}: {err:.2e}"
        m, c, g = k.static_terms(q, v)
        assert np.array_equal(m, pairs["mass_matrix"][0]) and np.array_equal(
            g, pairs["gravity_torque"][0]
        )
        assert np.array_equal(c, pairs["coriolis_force"][0])
    q[0, 3:7] *= 1.01
    with pytest.raises(InputError, match="quaternion"):
        k.mass_matrix(q)


@NO_CC
def test_floating_model_runs_the_kernels_on_large_batches():
    """FloatingModel's batched M, C, g, C v + g, τ, a take the kernels from KERNEL_BATCH on;
    a root quaternion off unit norm is refused there as on the reference path."""
    from bgcrane.rigid.model import KERNEL_BATCH

    model = bgcrane.load(ROBOTS / "ur5_robot.urdf", floating=True)
    ref = bgcrane.load(ROBOTS / "ur5_robot.urdf", floating=True)
    ref.fast = False
    q, v, x = _floating_states(model, KERNEL_BATCH, 8)
    for method, args in {
        "mass_matrix": (q,),
        "coriolis_matrix": (q, v),
        "gravity_torque": (q,),
        "nonlinear_effects": (q, v),
        "inverse_dynamics": (q, v, x),
        "forward_dynamics": (q, v, x),
    }.items():
        err = _error(getattr(model, method)(*args), getattr(ref, method)(*args))
        assert err <= RTOL.get(method, RTOL["static"]), f"{method}: {err:.2e}"
    assert {"forward_dynamics", "coriolis_matrix"} <= set(model.kernels().compiled)
    # the model checks the root quaternions once for itself and its kernels: still refused
    q[-1, 3:7] *= 1.0 + 1e-6
    for method in ("mass_matrix", "gravity_torque"):
        with pytest.raises(InputError, match="quaternion"):
            getattr(model, method)(q)
    with pytest.raises(InputError, match="quaternion"):
        model.coriolis_matrix(q, v)


@pytest.mark.parametrize("backend", BACKENDS)
def test_coriolis_matrix_kernel_keeps_the_identities(models, backend):
    """The kernel's C(q, q̇) is a Coriolis matrix of these models on its own terms, apart
    from the reference path it equals (test_kernels_equal_the_reference_on_chains_and_trees):
    C q̇ is the Newton-Euler bias kernel's velocity part, and Ṁ − 2C is skew-symmetric with
    Ṁ = Σ_k ∂M/∂q_k q̇_k from the reference's exact ∂M/∂q (CORIOLIS_IDENTITY_RTOL)."""
    worst = dict.fromkeys(CORIOLIS_IDENTITY_RTOL, 0.0)
    for label, model in models.items():
        k = ModelKernels(model, backend=backend)
        q, v, _ = _states(model, seed=8)
        c = k.coriolis_matrix(q, v)
        assert c.shape == (len(q), model.dof, model.dof)
        cv = np.einsum("bij,bj->bi", c, v)
        worst["C q̇"] = max(worst["C q̇"], _error(cv, k.coriolis_force(q, v)))
        mdot = np.einsum("bkij,bk->bij", model.mass_matrix_derivative(q), v)
        n = mdot - 2.0 * c
        skew = float(np.max(np.abs(n + np.swapaxes(n, 1, 2))) / np.max(np.abs(mdot)))
        worst["Ṁ − 2C skew"] = max(worst["Ṁ − 2C skew"], skew)
        assert np.max(np.abs(c)) > 0.0, label
    for name, bound in CORIOLIS_IDENTITY_RTOL.items():
        assert worst[name] <= bound, f"{backend} {name}: {worst[name]:.2e}"


#: A free flyer's compiled RK4 (and ModelKernels' numpy stages) against FloatingModel's
#: numpy rollout over 0.2 s at 1 ms: measured ≤ 2.2e-15 in q [m, rad, quaternion] and
#: 1.6e-15 of v's largest entry (solo12); ×100. The root quaternion stays unit to 2.2e-16.
FLOATING_ROLLOUT = {"q": 2.2e-13, "v_rel": 1.6e-13, "unit": 2.2e-14}


def test_floating_rollout_runs_the_kernel_and_equals_the_reference(tmp_path):
    """FloatingModel.rollout (RK4, the quaternion integrated in R⁴ and normalized) of a
    batch of three solo12 states and of a random tree with prismatic joints, 200 steps with
    constant joint efforts: on the compiled loop (from 4 × batch × steps ≥ KERNEL_BATCH
    evaluations) and on ModelKernels' numpy stages, against the reference's numpy stages
    (fast = False), FLOATING_ROLLOUT; one state over few steps stays on the reference path.
    With joint damping and efforts per step, the compiled loop equals the numpy stages too."""
    text, tip = random_chain_urdf(np.random.default_rng(91), 6, tree=True)
    path = tmp_path / "random_tree.urdf"
    path.write_text(text)
    for label, where, kw in (
        ("solo12", ROBOTS / "solo12.urdf", {}),
        ("random tree", path, {"tip_frame": tip}),
    ):
        ref = bgcrane.load(where, floating=True, **kw)
        ref.fast = False
        model = bgcrane.load(where, floating=True, **kw)
        q0, v0, tau = _floating_states(ref, 3, 7)
        v0, tau = 0.5 * v0, 0.05 * tau
        tau[:, :6] = 0.0  # free floating: efforts at the joints only
        qa, va = ref.rollout(q0, v0, dt_s=1e-3, duration_s=0.2, u=tau)
        assert qa.shape == (3, 201, model.nq) and va.shape == (3, 201, model.nv)
        assert np.max(np.abs(qa[:, -1] - qa[:, 0])) > 0.3, label  # it moved
        backends = {"numpy": ModelKernels(ref, backend="numpy")}
        if c_compiler() is not None:
            backends["c"] = model.kernels()
            model.rollout(q0[0], v0[0], dt_s=1e-3, duration_s=5e-3, u=tau[0])  # 20 evaluations
            assert "rollout" not in model.kernels().compiled
            qb, vb = model.rollout(q0, v0, dt_s=1e-3, duration_s=0.2, u=tau)  # 2400: the kernel
            assert "rollout" in model.kernels().compiled
            assert np.max(np.abs(qb - qa)) <= FLOATING_ROLLOUT["q"], label
            assert _error(vb, va) <= FLOATING_ROLLOUT["v_rel"], label
            one, _ = model.rollout(q0[1], v0[1], dt_s=1e-3, duration_s=0.6, u=tau[1])
            assert one.shape == (601, model.nq)
            norm = np.linalg.norm(one[:, 3:7], axis=1)
            assert np.max(np.abs(norm - 1.0)) <= FLOATING_ROLLOUT["unit"], label
        for name, kern in backends.items():
            out = kern.rollout(q0, v0, dt_s=1e-3, duration_s=0.2, u=tau)
            assert np.max(np.abs(out["q"] - qa)) <= FLOATING_ROLLOUT["q"], (label, name)
            assert _error(out["v"], va) <= FLOATING_ROLLOUT["v_rel"], (label, name)
            assert np.array_equal(out["q_end"], out["q"][:, -1])
        if "c" in backends:
            damping = 2.0 * np.diag(ref.mass_matrix(ref.neutral()))
            per_step = tau[:, None, :] * np.linspace(0.5, 1.5, 40)[None, :, None]
            kw_roll = {"dt_s": 1e-3, "duration_s": 0.04, "u": per_step, "damping_n_m_s": damping}
            a = backends["numpy"].rollout(q0, v0, **kw_roll)
            b = backends["c"].rollout(q0, v0, **kw_roll)
            assert np.max(np.abs(a["q"] - b["q"])) <= FLOATING_ROLLOUT["q"], label
            assert _error(b["v"], a["v"]) <= FLOATING_ROLLOUT["v_rel"], label
    with pytest.raises(InputError, match="q0/v0"):
        ModelKernels(ref, backend="numpy").rollout(q0[:, 1:], v0, dt_s=1e-3, duration_s=2e-3)
