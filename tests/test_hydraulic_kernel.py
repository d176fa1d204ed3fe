"""The hydraulic drive on compiled code (issue 35): the traced derivatives, the Rodas4P
integrator against exact solutions and scipy, the kernel's right-hand side, Jacobian and power
flows against the Python reference, and the whole lift against the reference run."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from bgcrane.control.lift import HYDRAULIC_START, hydraulic_lift_commands
from bgcrane.errors import InputError
from bgcrane.hydraulics import kernel as hk
from bgcrane.hydraulics.plants import LOSSES, CylinderBench
from bgcrane.hydraulics.solve import simulate as simulate_reference
from bgcrane.numerics import autodiff, codegen
from bgcrane.numerics.compiler import c_compiler
from bgcrane.numerics.stiff import StiffKernel
from bgcrane.scenarios import hydraulic_plant
from validate.stages import hydraulic_checks as hc

pytestmark = pytest.mark.skipif(c_compiler() is None, reason="the compiled path needs cc")

OPS = codegen.TRACE_OPS


def _traced(fn, names):
    """``fn`` and its Jacobian as plain Python functions of floats, from one trace."""
    trace = codegen.Trace()
    outs = list(fn(*(trace.var(n) for n in names)))
    tr, vals, jac = autodiff.differentiate(trace.lines, names, outs)
    flat = [*vals, *(x for row in jac for x in row)]
    body = [f"def g({', '.join(names)}):"]
    body += [f"    {line}" for line in codegen.live_lines(tr.lines, flat)]
    body.append(f"    return ({''.join(codegen._operand(v) + ', ' for v in flat)})")
    ns = {"np": np}
    exec(codegen.MAXIMUM_SOURCE + codegen.MINIMUM_SOURCE + "\n".join(body), ns)

    def run(*x):
        out = np.array(ns["g"](*x), dtype=float)
        return out[: len(outs)], out[len(outs) :].reshape(len(outs), len(names))

    return run


def test_differentiate_gives_every_rule_exactly():
    # Each hook's derivative against its formula: the same operations, so equal to round-off
    # (measured: at most 2 ulp of the largest term).
    def fn(x, y, z):
        return [
            OPS.log(x * y) ** 0.25,
            OPS.expm1(-z / 2.0) * x ** (-1.5),
            OPS.where(x > y, OPS.sqrt(x * x + z), OPS.tan(y) * OPS.cos(z)),
            OPS.maximum(x - z, 0.3) * OPS.sin(y) + OPS.minimum(x / y, z),
            OPS.exp(y) * OPS.log1p(z) - (-x),
        ]

    run = _traced(fn, ["x", "y", "z"])
    for x, y, z in [(1.3, 1.7, 0.4), (2.5, 0.9, 1.2), (0.4, 3.0, 2.0)]:
        _, jac = run(x, y, z)
        lg = np.log(x * y)
        want = np.array(
            [
                [0.25 * lg**-0.75 / x, 0.25 * lg**-0.75 / y, 0.0],
                [
                    -1.5 * np.expm1(-z / 2) * x**-2.5,
                    0.0,
                    -0.5 * np.exp(-z / 2) * x**-1.5,
                ],
                (
                    [x / np.sqrt(x * x + z), 0.0, 0.5 / np.sqrt(x * x + z)]
                    if x > y
                    else [0.0, np.cos(z) / np.cos(y) ** 2, -np.tan(y) * np.sin(z)]
                ),
                [
                    (np.sin(y) if x - z >= 0.3 else 0.0) + (1 / y if x / y <= z else 0.0),
                    (max(x - z, 0.3) * np.cos(y)) - (x / y**2 if x / y <= z else 0.0),
                    (-np.sin(y) if x - z >= 0.3 else 0.0) + (0.0 if x / y <= z else 1.0),
                ],
                [1.0, np.exp(y) * np.log1p(z), np.exp(y) / (1 + z)],
            ]
        )
        assert np.max(np.abs(jac - want) / (1.0 + np.abs(want))) <= 1e-14


def test_differentiate_refuses_a_line_it_does_not_know():
    with pytest.raises(InputError):
        autodiff.differentiate(["t0 = np.arctan(x)"], ["x"], [])


def _prothero_robinson():
    # y' = A (y − g(t)) + g'(t): the exact solution g(t) + e^{At} (y0 − g(0)), eigenvalues
    # −1 and −1e4 (stiff), g(t) = (sin t, cos 2t).
    a = np.array([[-1.0, 0.5], [0.0, -1.0e4]])

    def f(t, y):
        ops = codegen.ops_for(t)
        g = [ops.sin(t), ops.cos(2.0 * t)]
        dg = [ops.cos(t), -2.0 * ops.sin(2.0 * t)]
        d = [y[0] - g[0], y[1] - g[1]]
        return [a[0, 0] * d[0] + a[0, 1] * d[1] + dg[0], a[1, 1] * d[1] + dg[1]]

    def exact(t, y0):
        d0 = np.asarray(y0) - np.array([0.0, 1.0])
        return np.array([[np.sin(s), np.cos(2 * s)] + expm(a * s) @ d0 for s in t])

    return f, exact


def test_rodas4p_converges_on_a_stiff_problem_with_a_time_dependent_input():
    # The output at 401 times (most between steps) against the exact solution. Without
    # order reduction the error falls with the tolerance: measured 1.6e-4, 2.0e-6, 6.0e-9
    # at rtol = atol 1e-6, 1e-8, 1e-10 (the global error of a solution whose local error is
    # held to the tolerance; scipy's Radau: 1.7e-5, 3.4e-7 at the first two), so by at least
    # 30 per 100-fold tolerance, and within 300 tolerances.
    f, exact = _prothero_robinson()
    kernel = StiffKernel(f, 2, label="Prothero-Robinson")
    t = np.linspace(0.0, 5.0, 401)
    y0 = [0.3, 2.0]
    want = exact(t, y0)
    errors = []
    for tol in (1e-6, 1e-8, 1e-10):
        run = kernel.integrate(y0, 5.0, t, rtol=tol, atol=tol)
        errors.append(float(np.max(np.abs(run["y"] - want))))
        assert errors[-1] <= 300 * tol
    assert errors[0] / errors[1] >= 30 and errors[1] / errors[2] >= 30


def test_rodas4p_agrees_with_scipys_radau_on_van_der_pol():
    # μ = 1000 (stiff relaxation oscillations) over 1500 s: measured 4.5e-7 at rtol 1e-8
    # against Radau at 1e-12 (the global error grows in the fast jumps); bound 100 rtol.
    mu = 1000.0

    def f(t, y):
        return [y[1], mu * ((1.0 - y[0] * y[0]) * y[1]) - y[0]]

    t = np.linspace(0.0, 1500.0, 301)
    ref = solve_ivp(
        lambda _, y: np.array(f(0.0, y)), (0, 1500.0), [2.0, 0.0], method="Radau",
        rtol=1e-12, atol=1e-12, t_eval=t,
    )  # fmt: skip
    run = StiffKernel(f, 2, label="van der Pol").integrate(
        [2.0, 0.0], 1500.0, t, rtol=1e-8, atol=1e-8
    )
    assert np.max(np.abs(run["y"][:, 0] - ref.y[0])) <= 1e-6


def test_rodas4p_reports_a_failure_instead_of_returning_garbage():
    kernel = StiffKernel(lambda t, y: [y[0] * y[0]], 1, label="blow-up")  # y → ∞ at t = 1
    with pytest.raises(Exception, match="Rodas4P on blow-up failed"):
        kernel.integrate([1.0], 2.0, [0.0, 2.0], rtol=1e-8, atol=1e-8, max_steps=2000)


@pytest.fixture(scope="module")
def crane():
    plant = hydraulic_plant()
    x0 = plant.holding_state(
        HYDRAULIC_START, supply_pa=plant.hydraulics.pump.compensator_pressure_pa
    )
    return plant, x0, hk.kernel_for(plant, hydraulic_lift_commands)


def _random_states(plant, x0, rng, k):
    circ = plant.circuit
    off = plant.n - circ.n
    for _ in range(k):
        x = x0.copy()
        x[:off] += 1e-2 * rng.standard_normal(off)
        x[off:] *= 1.0 + 1e-3 * rng.standard_normal(circ.n)
        for v in circ.valves:  # every valve part open, so no orifice hides a dependence
            x[off + circ.index[f"{v.name}.spool"]] = v.spool_stroke_m * rng.choice([-0.6, 0.6])
            x[off + circ.index[f"{v.name}.spool_rate"]] = 0.01 * rng.standard_normal()
        yield float(rng.uniform(0.0, 12.0)), x


def test_kernel_equals_the_reference_equations_and_power_flows(crane):
    # The circuit from the same source (round-off), the crane's mechanics by generic
    # Newton-Euler against the closed form (measured 7.3e-14 relative to each rate's
    # scale; the bound the fast paths are held to, 1e-12).
    plant, x0, kernel = crane
    rng = np.random.default_rng(5)
    for t, x in _random_states(plant, x0, rng, 8):
        y = np.concatenate([x, np.zeros(3)])
        ref, act, w = plant.rates(t, x, hydraulic_lift_commands(t), parts=True)
        mine = kernel.kernel.rhs(t, y)
        scale = np.abs(ref) + np.max(np.abs(ref))
        assert np.max(np.abs(mine[: plant.n] - ref) / scale) <= 1e-12
        mech = float(plant.system.dissipation_power(x[:6], x[6:12]))
        want_work = [w["pump"], sum(w[k] for k in LOSSES) + mech, w["tank"]]
        assert np.allclose(mine[plant.n :], want_work, rtol=1e-12, atol=1e-6)
        g = kernel.kernel.outputs([t], y[None])[0]
        assert np.allclose(g[: kernel.n_act], act, rtol=1e-12, atol=1e-6)
        names = kernel.output_names[kernel.n_act : -1 - len(plant.circuit.valve_names)]
        for i, key in enumerate(names):
            assert g[kernel.n_act + i] == pytest.approx(w[key], rel=1e-12, abs=1e-9), key


def test_kernel_jacobian_against_central_differences(crane):
    # ∂f/∂y and ∂f/∂t by differentiation of the trace, against central differences at two
    # steps h and h/2: their own disagreement (truncation and rounding) bounds the error,
    plant, x0, kernel = crane
    rng = np.random.default_rng(7)
    for t, x in _random_states(plant, x0, rng, 3):
        y = np.concatenate([x, np.zeros(3)])
        jac, ft = kernel.kernel.jacobian(t, y)

        def central(j, h, y=y, t=t):
            if j < 0:
                return (kernel.kernel.rhs(t + h, y) - kernel.kernel.rhs(t - h, y)) / (2 * h)
            e = np.zeros(y.size)
            e[j] = h
            return (kernel.kernel.rhs(t, y + e) - kernel.kernel.rhs(t, y - e)) / (2 * h)

        for j in range(-1, y.size):
            # 1e-5 of the state (of 1 s for t; of 0.01 for a small velocity, where a
            # smaller step measured rounding, not the slope)
            base = 1e-5 * (1.0 if j < 0 else max(abs(y[j]), 1e-2 if j < 12 else 1e-9))
            coarse, fine = central(j, base), central(j, base / 2)
            mine = ft if j < 0 else jac[:, j]
            # and the rounding of f itself, ~100 ulp of |f| over the step (the loss work's
            # rate, 3.7 MW, measured 5e-5 off at a step of 1e-7 from that alone).
            f0 = np.abs(kernel.kernel.rhs(t, y))
            floor = 1e-14 * f0 / (base / 2) + 1e-9 * (np.max(np.abs(mine)) + 1e-300)
            assert np.all(np.abs(mine - fine) <= 8 * np.abs(coarse - fine) + floor), j


@pytest.mark.parametrize("beta", [1.2e9, 1.2e11])
def test_bench_compiled_against_the_reference(beta):
    # The bench lifting 100 t (the stiff-oil check's case): both at rtol 1e-8 against the
    # compiled run at 1e-11, in units of (atol + rtol max|x|): measured 8.5 and 51 for the
    # compiled run (Rodas4P, order 4) at β = 1.2e9 and 1.2e11, 0.85 and 4.7 for the
    # reference (Radau, order 5), the worst the piston's speed; bound 150.
    bench = CylinderBench(_with_beta(beta), "boom_cylinder", hc.BENCH_MASS_KG)
    x0 = bench.holding_state(1.0, supply_pa=1e7)
    args = (bench, x0, hc.lift_commands, 1.0)
    tight = hk.simulate(*args, samples=101, rtol=1e-11, backend="compiled")
    fast = hk.simulate(*args, samples=101, rtol=1e-8, backend="compiled")
    ref = simulate_reference(*args, samples=101, rtol=1e-8)
    circ = bench.circuit
    atol = np.full(bench.n, 1e-9)
    atol[2:] = [1e-9 if k.endswith(("spool", "spool_rate")) else 1e-13 for k in circ.names]
    scale = atol + 1e-8 * np.max(np.abs(tight["x"]), axis=0)
    for run in (fast, ref):
        assert np.max(np.abs(run["x"] - tight["x"]) / scale) <= 150


def _with_beta(beta):
    from bgcrane.hydraulics.loader import load_hydraulics

    return load_hydraulics().with_bulk_modulus(beta)


def test_the_whole_lift_compiled_and_reference_agree(crane):
    # Both at rtol 1e-7 against the compiled run at 1e-11 (its own error 1e4 times smaller):
    # every state within 600 (atol + rtol max|x|) of it, measured 230 (compiled) and 231
    # (the reference, scipy's Radau on the Python equations), the worst the knuckle's rate,
    # a small velocity whose global error builds up over the lift; every power, flow and
    # pressure within 2e-2 of its largest value (measured 8.2e-3 for the compiled run's
    # make-up valves, a 200 W flow opening at a kink of its law; 4.2e-4 for the reference).
    plant, x0, _ = crane
    args = (plant, x0, hydraulic_lift_commands, 12.0)
    tight = hk.simulate(*args, samples=1201, rtol=1e-11, backend="compiled")
    fast = hk.simulate(*args, samples=1201, rtol=1e-7, backend="compiled")
    ref = hk.simulate(*args, samples=1201, rtol=1e-7, backend="python")
    assert str(fast["integrator"]) == "Rodas4P" and str(ref["integrator"]) == "Radau"
    circ = plant.circuit
    atol = np.full(plant.n, 1e-9)
    atol[12:] = [1e-9 if k.endswith(("spool", "spool_rate")) else 1e-13 for k in circ.names]
    scale = atol + 1e-7 * np.max(np.abs(tight["x"]), axis=0)
    keys = [k for k in ref if k not in ("t", "x", "nfev", "njev", "integrator")]
    assert set(keys) <= set(fast)
    for run in (fast, ref):
        assert np.max(np.abs(run["x"] - tight["x"]) / scale) <= 600
        for k in keys:
            big = np.max(np.abs(tight[k]))
            assert np.max(np.abs(np.asarray(run[k]) - tight[k])) <= 2e-2 * big + 1e-12, k


def test_commands_that_do_not_trace_fall_back_or_are_refused():
    plant = hydraulic_plant()
    x0 = plant.holding_state(HYDRAULIC_START)

    def branchy(t):
        return {"luff": 0.5 if t > 0.1 else 0.0}

    with pytest.raises(InputError, match="no branch on a traced value"):
        hk.simulate(plant, x0, branchy, 0.05, samples=3, backend="compiled")
    out = hk.simulate(plant, x0, branchy, 0.05, samples=3, backend="auto")
    assert str(out["integrator"]) == "Radau"


def test_a_command_beyond_the_stroke_is_refused():
    plant = hydraulic_plant()
    x0 = plant.holding_state(HYDRAULIC_START)
    with pytest.raises(InputError, match="command of valve 'luff' at t = "):
        hk.simulate(plant, x0, lambda t: {"luff": 2.0 * t}, 1.0, samples=5, backend="compiled")
