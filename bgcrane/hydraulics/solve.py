"""The stiff solve of a hydraulic plant: scipy's implicit integrator with the Jacobian's
sparsity and the states' absolute tolerances."""

from __future__ import annotations

import numpy as np

from bgcrane.errors import InputError, NumericalError
from bgcrane.hydraulics.circuit import Circuit
from bgcrane.hydraulics.plants import LOSSES, HydraulicCrane

__all__ = [
    "absolute_tolerances",
    "simulate",
]


def _losses(w: dict) -> float:
    return sum(w[k] for k in LOSSES)


def _sparsity(rhs, y0: np.ndarray, n: int, off: int, circ: Circuit) -> np.ndarray:
    """The (n + 3, n + 3) pattern of ∂ẏ/∂y (see :func:`simulate`), without the work rows."""
    rng = np.random.default_rng(0)
    pattern = np.zeros((y0.size, y0.size), dtype=bool)
    for _ in range(3):
        y = y0.copy()
        y[off : off + circ.n] *= 1.0 + 1e-3 * rng.standard_normal(circ.n)
        y[: off // 2] += 1e-3 * rng.standard_normal(off // 2)
        y[off // 2 : off] += 1e-2 * rng.standard_normal(off // 2)
        for v in circ.valves:
            i = off + circ.index[f"{v.name}.spool"]
            y[i] = v.spool_stroke_m * rng.choice([-0.6, 0.6])
        for j in range(n):
            h = 1e-6 * max(abs(y[j]), 1e-3)
            e = np.zeros(y.size)
            e[j] = h
            pattern[:, j] |= rhs(0.0, y + e) != rhs(0.0, y - e)
    pattern[n:, :] = False
    pattern[np.arange(y0.size), np.arange(y0.size)] = True
    return pattern


def absolute_tolerances(plant) -> np.ndarray:
    """The integrators' absolute tolerances of a plant's state with its three work states,
    shape (plant.n + 3,): 1e-9 for the mechanics and the spools [m, rad, m/s], 1e-13 m³ for
    the oil volumes, 1e-6 J for the works."""
    circ = plant.circuit
    off = plant.n - circ.n
    atol = np.full(plant.n + 3, 1e-9)
    atol[off : off + circ.n] = [
        1e-9 if k.endswith(("spool", "spool_rate")) else 1e-13 for k in circ.names
    ]
    atol[-3:] = 1e-6
    return atol


def simulate(
    plant,
    x0,
    commands,
    duration_s: float,
    *,
    samples: int = 401,
    method: str = "Radau",
    rtol: float = 1e-9,
) -> dict[str, np.ndarray]:
    """Integrate a :class:`HydraulicCrane` or :class:`CylinderBench` with a stiff (implicit,
    adaptive) scipy integrator, with the work of the pump and of every loss as extra states
    so that the energy balance can be closed over the run.

    Args:
        plant: the plant.
        x0: initial state (plant.n,).
        commands: function t [s] -> valve commands (dict valve -> [-1, 1]).
        duration_s: duration [s].
        samples: output times (evenly spaced, both ends included).
        method: 'Radau', 'BDF' or 'LSODA' (scipy.integrate.solve_ivp).
        rtol: relative tolerance.

    Returns:
        ``t`` (k,), ``x`` (k, n), ``efforts`` (k, n_act: the crane's (slew torque, cylinder
        forces), the bench's force), ``energy`` (k,) stored [J], ``pump_work``,
        ``loss_work`` (circuit and, on the crane, the wire's damper), ``tank_work`` (k,) [J],
        the powers of :meth:`Circuit.evaluate` (k,) each, ``pressure.<node>`` (k,) [Pa],
        ``nfev`` and ``njev``.

    Raises:
        NumericalError: if the integrator fails.
    """
    from scipy.integrate import solve_ivp

    if method not in ("Radau", "BDF", "LSODA"):
        raise InputError("method", "'Radau', 'BDF' or 'LSODA'", method)
    crane = isinstance(plant, HydraulicCrane)
    circ = plant.circuit
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (plant.n,):
        raise InputError("x0", f"shape ({plant.n},)", x0.shape)
    off = 12 if crane else 2
    circ.check_spools(x0[off:])

    def parts(t: float, x: np.ndarray):
        xdot, act, w = plant.rates(t, x, commands(t), parts=True)
        mech = float(plant.system.dissipation_power(x[:6], x[6:12])) if crane else 0.0
        return act, xdot, w, mech

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        _, xdot, w, mech = parts(t, y[: plant.n])
        return np.concatenate([xdot, [w["pump"], _losses(w) + mech, w["tank"]]])

    atol = absolute_tolerances(plant)
    t_eval = np.linspace(0.0, float(duration_s), int(samples))
    y0 = np.concatenate([x0, np.zeros(3)])
    extra = {}
    if method != "LSODA":
        # Which states each rate depends on, from central differences at a few states with
        # every valve part open (so that no orifice hides a dependence), the work states
        # left out (nothing depends on them; their rows only integrate): the finite-
        # difference Jacobian then needs a handful of column groups instead of n.
        extra["jac_sparsity"] = _sparsity(rhs, y0, plant.n, off, circ)
    # Nothing depends on the work states, so scipy's finite-difference Jacobian keeps growing
    # its step for their (empty) columns until it overflows: harmless (those columns are
    # never used), silenced here only.
    with np.errstate(over="ignore", invalid="ignore"):
        sol = solve_ivp(
            rhs,
            (0.0, float(duration_s)),
            y0,
            method=method,
            t_eval=t_eval,
            rtol=rtol,
            atol=atol,
            **extra,
        )
    if not sol.success:
        raise NumericalError(f"{method} failed: {sol.message}", time_s=float(sol.t[-1]))
    out: dict[str, np.ndarray] = {"t": sol.t, "x": sol.y[: plant.n].T}
    out["pump_work"], out["loss_work"], out["tank_work"] = sol.y[-3], sol.y[-2], sol.y[-1]
    rows = [parts(t, x) for t, x in zip(sol.t, out["x"], strict=True)]
    out["efforts"] = np.array([r[0] for r in rows])
    for key in rows[0][2]:
        out[key] = np.array([r[2][key] for r in rows])
    out["mechanical_losses"] = np.array([r[3] for r in rows])
    names = list(circ.volumes([0.0] * len(circ.cylinders)))
    for k in names:
        out[f"pressure.{k}"] = np.empty(len(sol.t))
    energy = np.empty(len(sol.t))
    for i, x in enumerate(out["x"]):
        energy[i] = plant.energy(x)["total"]
        for k, p in circ.pressures(x[off:], plant.piston_positions(x)).items():
            out[f"pressure.{k}"][i] = p
    out["energy"] = energy
    out["nfev"], out["njev"] = np.array(sol.nfev), np.array(sol.njev)
    return out
