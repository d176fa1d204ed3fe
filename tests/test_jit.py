"""The compiled backend of CraneRollout equals the numpy path it is generated from.

numba is in the test extra, so it is imported outright (no skip). Compiling one loop of one
kernel takes ~0.5-1 s here; the fixtures build each system's CraneRollout once per module and
the kernels are cached per source within the process.
"""

from __future__ import annotations

import dataclasses
import os
import sys

import numba  # noqa: F401  (the test extra has it: a missing numba fails here, not skips)
import numpy as np
import pytest

from bgcrane.crane import rollout as fast
from bgcrane.crane.system import CraneSystem
from bgcrane.errors import InputError, NumericalError
from bgcrane.laws.wire import WIRE_LAWS
from bgcrane.numerics import codegen

from .test_fast_paths import _states  # the same random crane states

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

#: Tolerances, each with its reason.
TOL = {
    # The compiled right-hand side does the numpy path's operations in the same order and
    # grouping, with IEEE semantics (no fast-math, no contraction into FMA); only the math
    # library's tan and sqrt may round differently in the last bit (seen: 98% of the entries
    # bitwise equal, the rest within 4e-15 of the component's largest value); 1e-13 leaves
    # a decade, while any changed formula shows at 1e-6 or more.
    "rhs_rel": 1e-13,
    # 300 RK4 steps of both: those last-bit differences grow through the stiff wire
    # (k = 4e6 N/m, the payload's period ~10 ms) and the slack/taut switches (seen: 4e-15 m
    # and 1.4e-14 m/s after 500 steps); 1e-12 of the state's size [rad, m, rad/s, m/s].
    "rollout_rel": 1e-12,
    # Against CraneSystem.acceleration, as in test_fast_paths.py.
    "crane_system_rel": 1e-12,
}


@pytest.fixture(scope="module")
def pairs() -> dict[str, tuple[fast.CraneRollout, fast.CraneRollout]]:
    """(compiled, numpy) CraneRollouts of the damped crane with each wire semantics and of the
    bare crane."""
    out = {}
    for sem in WIRE_LAWS:
        system = CraneSystem(wire_semantics=sem, damping_n_m_s=[2.0e5, 4.0e5, 1.0e5])
        out[sem] = tuple(fast.CraneRollout(system, backend=b) for b in ("numba", "numpy"))
        if sem == "smooth_cable":
            out["bare"] = tuple(
                fast.CraneRollout(system, payload=False, backend=b) for b in ("numba", "numpy")
            )
    return out


def _rel(a, b) -> float:
    return float(np.max(np.abs(a - b) / np.max(np.abs(b), axis=0)))


# ---------------------------------------------------------------------------- right-hand side
@pytest.mark.parametrize("case", [*WIRE_LAWS, "bare"])
def test_compiled_rhs_equals_numpy_and_crane_system(pairs, case):
    """The compiled right-hand side equals the numpy one to 1e-13 of each component's largest
    value (with and without efforts), and CraneSystem.acceleration to 1e-12, at 300 states."""
    jit, ref = pairs[case]
    system = jit.system
    q, v, u = _states(np.random.default_rng(11), system, 300)
    q, v = q[:, : jit.n], v[:, : jit.n]
    got = jit.acceleration(q, v, u)
    assert got.shape == (300, jit.n)
    assert _rel(got, ref.acceleration(q, v, u)) <= TOL["rhs_rel"]
    assert _rel(jit.acceleration(q, v), ref.acceleration(q, v)) <= TOL["rhs_rel"]
    if case != "bare":
        want = np.array([system.acceleration(q[i], v[i], u[i]) for i in range(len(q))])
        assert _rel(got, want) <= TOL["crane_system_rel"]
    np.testing.assert_array_equal(jit.acceleration(q[3], v[3], u[3]), got[3])


# ---------------------------------------------------------------------------- rollouts
@pytest.mark.parametrize("case", [*WIRE_LAWS, "bare"])
def test_compiled_rollout_equals_numpy(pairs, case):
    """300 RK4 steps with efforts changing every step (and, for the payload cases, with none
    and held ones): the compiled rollout equals the numpy one to 1e-12 of the state's size."""
    jit, ref = pairs[case]
    rng = np.random.default_rng(12)
    q0, v0, u = _states(rng, jit.system, 6, slack_share=0.5)
    q0, v0 = q0[:, : jit.n], v0[:, : jit.n]
    per_step = u[:, None, :] * rng.uniform(-1.0, 1.0, (6, 300, 3))
    controls = [per_step] if case == "bare" else [per_step, None, u]
    for control in controls:
        a = jit.rollout(q0, v0, dt_s=1e-3, duration_s=0.3, u=control)
        b = ref.rollout(q0, v0, dt_s=1e-3, duration_s=0.3, u=control)
        assert a["q"].shape == b["q"].shape == (6, 301, jit.n)
        np.testing.assert_array_equal(a["t"], b["t"])
        scale = np.max(np.abs(b["q"])) + np.max(np.abs(b["v"]))
        assert np.max(np.abs(a["q"] - b["q"])) <= TOL["rollout_rel"] * scale
        assert np.max(np.abs(a["v"] - b["v"])) <= TOL["rollout_rel"] * scale
    # The payload moved by metres: agreement is not trivial.
    if case != "bare":
        assert np.max(np.abs(b["q"][:, :, 3:] - b["q"][:, :1, 3:])) > 0.1


def test_thread_count_does_not_change_the_result(pairs):
    """Each state's trajectory is computed alone: 1, 2 and 3 threads (uneven shares of 7
    states), recorded or not, give bitwise the same states."""
    jit, _ = pairs["physical"]
    q0, v0, u = _states(np.random.default_rng(13), jit.system, 7, slack_share=0.5)
    runs = [jit.rollout(q0, v0, dt_s=1e-3, duration_s=0.2, u=u, threads=t) for t in (1, 2, 3)]
    assert [r["threads"] for r in runs] == [1, 2, 3]
    for r in runs[1:]:
        np.testing.assert_array_equal(r["q"], runs[0]["q"])
        np.testing.assert_array_equal(r["v"], runs[0]["v"])
    last = jit.rollout(q0, v0, dt_s=1e-3, duration_s=0.2, u=u, threads=2, record=False)
    np.testing.assert_array_equal(last["q"], runs[0]["q"][:, -1])
    np.testing.assert_array_equal(last["v"], runs[0]["v"][:, -1])
    # More threads than states: one per state.
    assert jit.rollout(q0[:2], v0[:2], dt_s=1e-3, duration_s=0.001, threads=16)["threads"] == 2


def test_compiled_rollout_detects_nan(pairs):
    """A state that becomes NaN mid-run raises NumericalError at the same time as the numpy
    path reports, recorded or not."""
    jit, ref = pairs["smooth_cable"]
    q0, v0, u = _states(np.random.default_rng(14), jit.system, 3)
    v0[1, 4] = np.nan  # finite q at t = 0; NaN from the first step on
    for record in (True, False):
        errors = []
        for roll in (jit, ref):
            with pytest.raises(NumericalError) as info:
                roll.rollout(q0, v0, dt_s=1e-3, duration_s=0.01, u=u, record=record)
            errors.append(info.value.time_s)
        assert errors[0] == errors[1]


def test_threads_and_backend_are_checked(pairs, monkeypatch):
    """Bad thread counts and backends raise InputError naming the argument; backend='numba'
    without numba says how to install it, and 'auto' falls back to numpy."""
    jit, ref = pairs["smooth_cable"]
    q0, v0, _ = _states(np.random.default_rng(15), jit.system, 2)
    for bad in (0, -1, 1.5, True):
        with pytest.raises(InputError, match="threads"):
            jit.rollout(q0, v0, dt_s=1e-3, duration_s=0.001, threads=bad)
    with pytest.raises(InputError, match="threads"):
        ref.rollout(q0, v0, dt_s=1e-3, duration_s=0.001, threads=2)
    assert ref.rollout(q0, v0, dt_s=1e-3, duration_s=0.001, threads=1)["threads"] == 1
    with pytest.raises(InputError, match="backend"):
        fast.CraneRollout(jit.system, backend="cuda")
    monkeypatch.setitem(sys.modules, "numba", None)  # `import numba` raises ImportError
    with pytest.raises(InputError, match="pip install"):
        fast.CraneRollout(jit.system, backend="numba")
    assert fast.CraneRollout(jit.system, backend="auto").backend == "numpy"
    assert jit.backend == "numba" and ref.backend == "numpy"


def test_compile_time_is_counted_once():
    """The first CraneRollout of a system (here: one no other test builds) records its compile
    time; a second one of the same system reuses the compiled kernel (no compile time)."""
    system = CraneSystem(wire_semantics="smooth_cable", damping_n_m_s=[1.0e5, 3.0e5, 7.0e4])
    first = fast.CraneRollout(system, backend="numba")
    assert first.compile() > 0.0 and first.compile_seconds > 0.0
    assert fast.CraneRollout(system, backend="numba").compile() == 0.0
    assert fast.CraneRollout(system, backend="numpy").compile() == 0.0


_CACHE_CHILD = """
import json, sys
import numpy as np
from bgcrane.crane import rollout as fast
from bgcrane.crane.system import CraneSystem
roll = fast.CraneRollout(CraneSystem(wire_semantics="smooth_cable", damping_n_m_s=[{d}]),
                         backend="numba")
seconds = roll.compile()
q0, v0 = roll.system.hanging_state((0.2, 0.6, -0.7))
out = roll.rollout(q0, v0 + 0.1, dt_s=1e-3, duration_s=0.3, u=(1e4, 2e5, -1e5), record=False)
print(json.dumps({{"seconds": seconds, "cached": roll._kernels[True].cached,
                  "q": out["q"].tolist(), "v": out["v"].tolist()}}))
"""


def test_kernel_cache_is_reused_by_a_later_process(tmp_path):
    """With the on-disk cache, a second process loads the machine code the first compiled
    (its compile step is a small fraction of the first's) and computes the same numbers bit
    for bit; with the cache off the kernel is compiled in memory and writes nothing."""
    import json
    import subprocess

    from bgcrane.paths import CACHE_ENV

    code = _CACHE_CHILD.format(d="3.0e5, 1.0e5, 2.0e4")  # a system no other test builds

    def child(cache: str) -> dict:
        env = {**os.environ, CACHE_ENV: cache}
        done = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
        )
        return json.loads(done.stdout.strip().splitlines()[-1])

    folder = tmp_path / "kernels"
    cold, warm = child(str(folder)), child(str(folder))
    assert cold["cached"] and warm["cached"]
    assert warm["seconds"] < 0.25 * cold["seconds"], (cold["seconds"], warm["seconds"])
    assert warm["q"] == cold["q"] and warm["v"] == cold["v"]
    assert list(folder.glob("kernel_*.py")) and list(folder.glob("__pycache__/*.nbc"))
    off = child("off")
    assert not off["cached"] and off["q"] == cold["q"] and off["v"] == cold["v"]


# ---------------------------------------------------------------------------- generated source
def _python_rhs(source: str):
    """The generated ``rhs`` run as plain Python (no compiler)."""
    namespace = {"np": np}
    exec(source, namespace)
    return namespace["rhs"]


def test_kernel_is_generated_from_the_urdf_links(pairs):
    """The kernel follows the generic source (bgcrane.rigid.newton_euler on the URDF's links), not a
    copy of it: with the jib 1 % heavier in the links, the regenerated source changes, and
    run as Python it equals the numpy path under the same change; unchanged, it is the same
    source and equals the numpy path."""
    jit, _ = pairs["smooth_cable"]
    system = jit.system
    q, v, u = _states(np.random.default_rng(16), system, 20)
    plain = jit.kernel_source()

    def check(roll, links=None) -> str:
        if links is not None:
            roll._links = links
        src = roll.kernel_source()
        rhs = _python_rhs(src)
        got = np.array([rhs(*q[i], *v[i], *u[i]) for i in range(len(q))])
        want = fast.CraneRollout(system, backend="numpy")
        if links is not None:
            want._links = links
            want._fold_arm()
        assert _rel(got, want.acceleration(q, v, u)) <= TOL["rhs_rel"]
        return src

    assert check(jit) == plain
    links = list(jit._links)
    links[2] = dataclasses.replace(links[2], mass_kg=links[2].mass_kg * 1.01)
    heavier = check(fast.CraneRollout(system, backend="numba"), tuple(links))
    assert heavier != plain
    one = (*q[0], *v[0], *u[0])
    assert np.any(np.array(_python_rhs(heavier)(*one)) != np.array(_python_rhs(plain)(*one)))


def test_tracer_writes_exact_constants_and_refuses_branches():
    """Constants are written by repr (read back bitwise), negatives parenthesized, non-finite
    ones refused; a branch on a traced value raises InputError."""
    for x in (0.1, -1.0 / 3.0, 5e-324, 1.7976931348623157e308, 2):
        assert float(eval(codegen.literal(x))) == float(x)
    assert codegen.literal(-2.5) == "(-2.5)"
    with pytest.raises(InputError):
        codegen.literal(float("nan"))
    trace = codegen.Trace()
    x = trace.var("x")
    y = (2.0 * x - 1.0) / x
    assert trace.lines == ["t0 = 2.0 * x", "t1 = t0 - 1.0", "t2 = t1 / x"]
    assert y.name == "t2"
    with pytest.raises(InputError, match="branch"):
        bool(x > 0.0)
