"""The hydraulic drive on compiled code: the circuit's node equations, the crane's mechanics
and the valve commands traced into one kernel with its exact Jacobian, integrated by Rodas4P.

The one source is the reference's: :meth:`bgcrane.hydraulics.circuit.Circuit.equations` (every
component law of :mod:`bgcrane.hydraulics` and :mod:`bgcrane.laws.oil`), the plants' piston
kinematics, the operator's command function and, for the crane, the mechanics of
:class:`bgcrane.crane.rollout.CraneRollout` (generic Newton-Euler, the wire and payload; the
reference
:class:`bgcrane.hydraulics.plants.HydraulicCrane` uses the closed form
:meth:`bgcrane.crane.system.CraneSystem.acceleration`, held to it within 1e-12 by the tests).
Each is evaluated once on tracers (:mod:`bgcrane.numerics.codegen`), differentiated by
:func:`bgcrane.numerics.autodiff.differentiate` and compiled by numba
(:class:`bgcrane.numerics.stiff.StiffKernel`); nothing is re-typed.

:func:`simulate` returns what :func:`bgcrane.hydraulics.solve.simulate` returns (the same keys,
units and sampling), so the checks read either; ``backend="python"`` is the reference (scipy's
Radau on the Python right-hand side, finite-difference Jacobian).
"""

from __future__ import annotations

import threading

import numpy as np

from bgcrane.crane.rollout import CraneRollout
from bgcrane.errors import InputError, NumericalError
from bgcrane.hydraulics.plants import LOSSES, CylinderBench, HydraulicCrane
from bgcrane.hydraulics.solve import absolute_tolerances
from bgcrane.hydraulics.solve import simulate as simulate_reference
from bgcrane.numerics.compiler import c_compiler
from bgcrane.numerics.stiff import StiffKernel

__all__ = ["BACKENDS", "HydraulicKernel", "kernel_for", "resolve_backend", "simulate"]

#: Backends of :func:`simulate`.
BACKENDS = ("auto", "compiled", "python")

#: The compiled path's largest step [s]: a tenth of the fastest command ramp the shipped
#: scenarios use (the bench's 0.2 s opening), so that no step strides over the start of a
#: command whose first instants the error estimate would not see.
MAX_STEP_S = 0.02


def _command_list(circuit, u) -> list:
    """The commands of a command function's dict in ``valve_names`` order (0 where absent).

    Raises:
        InputError: a valve not in the circuit.
    """
    unknown = sorted(set(u) - set(circuit.valve_names))
    if unknown:
        raise InputError("valve commands", f"valves among {circuit.valve_names}", unknown)
    return [u.get(name, 0.0) for name in circuit.valve_names]


class HydraulicKernel:
    """A plant's state equations with the work states (pump, losses, tank), traced into
    compiled code with its Jacobian, and the outputs the reference run records.

    State y = (the plant's state (plant.n,), pump work, loss work, tank work [J]), as in
    :func:`bgcrane.hydraulics.solve.simulate`.

    Args:
        plant: a :class:`bgcrane.hydraulics.plants.HydraulicCrane` (fixed base, no winch) or
            :class:`bgcrane.hydraulics.plants.CylinderBench`.
        commands: the operator: t [s] -> dict valve -> command, written so that it traces
            (:func:`bgcrane.numerics.codegen.ops_for` for ``min``, ``max``, branches on t).

    Attributes:
        kernel: the :class:`bgcrane.numerics.stiff.StiffKernel`.
        output_names: the recorded outputs, in the kernel's order.

    Raises:
        InputError: the commands (or the plant) do not trace, or numba is missing.
    """

    def __init__(self, plant, commands):
        self.plant = plant
        self.crane = isinstance(plant, HydraulicCrane)
        if not self.crane and not isinstance(plant, CylinderBench):
            raise InputError("plant", "a HydraulicCrane or a CylinderBench", type(plant).__name__)
        self.circuit = plant.circuit
        self.off = 12 if self.crane else 2
        self.n = plant.n + 3
        self.rollout = (
            CraneRollout(plant.system, payload=True, backend="numpy") if self.crane else None
        )
        self._keys: list[str] | None = None
        self.kernel = StiffKernel(
            lambda t, y: self._rates(commands, t, y)[0],
            self.n,
            outputs=lambda t, y: self._outputs(commands, t, y),
            label=type(plant).__name__,
        )
        self.output_names = [
            *(["efforts"] * self.n_act),
            *self._keys,
            "mechanical_losses",
            *(f"command.{v}" for v in self.circuit.valve_names),
        ]

    @property
    def n_act(self) -> int:
        """Efforts recorded: the crane's slew torque and cylinder forces, the bench's force."""
        return 1 + len(self.circuit.cylinders) if self.crane else 1

    def _rates(self, commands, t, y):
        """(ẏ, efforts, powers, mechanical losses) as traced values."""
        circ, plant = self.circuit, self.plant
        cmd = _command_list(circ, commands(t))
        off = self.off
        xh = y[off : off + circ.n]
        if self.crane:
            q, v = y[:6], y[6:12]
            s, sd = plant.pistons(q, v)
            dxh, forces, torque, w = circ.equations(
                xh, s, sd, v[plant.motor_joint], cmd, parts=True
            )
            act = [torque, *forces]
            aux: dict = {}
            qdd = self.rollout.traced_acceleration(q, v, act, aux)
            mech = plant.system.dissipation(v, aux["stretch"], aux["tension"], aux["rate"])
            head = [*v, *qdd]
        else:
            dxh, forces, _, w = circ.equations(xh, y[:1], y[1:2], 0.0, cmd, parts=True)
            act = forces
            head = [y[1], forces[0] / plant.mass_kg - plant.gravity_m_s2]
            mech = 0.0
        losses = 0.0
        for key in LOSSES:
            losses = losses + w[key]
        return [*head, *dxh, w["pump"], losses + mech, w["tank"]], act, w, mech

    def _outputs(self, commands, t, y):
        _, act, w, mech = self._rates(commands, t, y)
        self._keys = sorted(w)
        cmd = _command_list(self.circuit, commands(t))
        return [*act, *(w[k] for k in self._keys), mech, *cmd]


_KERNELS: dict[tuple, HydraulicKernel] = {}
_KERNELS_LOCK = threading.Lock()


def _fingerprint(plant, commands) -> tuple:
    """What a plant's kernel depends on: its parameters (frozen dataclasses: their repr) and
    the command function (its code object and closure values)."""
    code = getattr(commands, "__code__", None)
    closure = tuple(repr(c.cell_contents) for c in (getattr(commands, "__closure__", None) or ()))
    if isinstance(plant, HydraulicCrane):
        sysm = plant.system
        parts = (
            "crane", repr(plant.hydraulics), sysm.wire_semantics, repr(sysm.equipment),
            sysm.model.urdf_path if hasattr(sysm.model, "urdf_path") else None,
            float(sysm.stiffness_n_m), float(sysm.damping_n_s_m), float(sysm.rest_length_m),
            float(sysm.mass_kg), tuple(np.asarray(sysm.damping_n_m_s, float).tolist()),
            tuple(np.asarray(sysm.gravity_m_s2, float).tolist()),
        )  # fmt: skip
    else:
        parts = (
            "bench", repr(plant.circuit.h), plant.cylinder.name, plant.mass_kg,
            plant.gravity_m_s2,
        )  # fmt: skip
    return (*parts, code, closure)


def kernel_for(plant, commands) -> HydraulicKernel:
    """The :class:`HydraulicKernel` of a plant and command function, traced once per process
    for the same parameters and commands."""
    key = _fingerprint(plant, commands)
    with _KERNELS_LOCK:
        kernel = _KERNELS.get(key)
        if kernel is None:
            kernel = _KERNELS[key] = HydraulicKernel(plant, commands)
        return kernel


def resolve_backend(backend: str) -> str:
    """``"compiled"`` or ``"python"``: ``"auto"`` is compiled where a C compiler works.

    Raises:
        InputError: an unknown backend.
    """
    if backend not in BACKENDS:
        raise InputError("backend", f"one of {BACKENDS}", repr(backend))
    if backend == "auto":
        return "compiled" if c_compiler() is not None else "python"
    return backend


def simulate(
    plant,
    x0,
    commands,
    duration_s: float,
    *,
    samples: int = 401,
    rtol: float = 1e-9,
    backend: str = "auto",
) -> dict[str, np.ndarray]:
    """Integrate a :class:`HydraulicCrane` or :class:`CylinderBench` with the work of the
    pump and of every loss as extra states, as :func:`bgcrane.hydraulics.solve.simulate`.

    Args:
        plant, x0, commands, duration_s, samples, rtol: as the reference's (the tolerances'
            per-state absolute parts too).
        backend: ``"compiled"`` (Rodas4P on the traced kernel, :class:`HydraulicKernel`),
            ``"python"`` (the reference: scipy's Radau on the Python right-hand side) or
            ``"auto"`` (compiled when a C compiler works and the commands trace, else
            python).

    Returns:
        The reference's keys (``t``, ``x``, ``efforts``, ``energy``, ``pump_work``,
        ``loss_work``, ``tank_work``, every power, ``mechanical_losses``,
        ``pressure.<node>``, ``nfev``, ``njev``), and ``integrator`` (the method's name),
        with the compiled path ``steps`` and ``rejected``.

    Raises:
        InputError: bad arguments; with ``"compiled"``, commands that do not trace.
        NumericalError: the integrator failed.
    """
    if backend not in BACKENDS:
        raise InputError("backend", f"one of {BACKENDS}", repr(backend))
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (plant.n,):
        raise InputError("x0", f"shape ({plant.n},)", x0.shape)
    if backend != "python":
        try:
            kernel = kernel_for(plant, commands)
        except InputError:
            if backend == "compiled":
                raise
            kernel = None
    if backend == "python" or kernel is None:
        out = simulate_reference(
            plant, x0, commands, duration_s, samples=samples, method="Radau", rtol=rtol
        )
        out["integrator"] = np.array("Radau")
        return out
    circ = plant.circuit
    off = kernel.off
    circ.check_spools(x0[off:])
    t_eval = np.linspace(0.0, float(duration_s), int(samples))
    atol = absolute_tolerances(plant)
    y0 = np.concatenate([x0, np.zeros(3)])
    with np.errstate(all="ignore"):  # the state is checked below, not warned about
        run = kernel.kernel.integrate(
            y0, float(duration_s), t_eval, rtol=rtol, atol=atol, max_step_s=MAX_STEP_S
        )
    y = run["y"]
    if not np.all(np.isfinite(y)):
        bad = int(np.argmax(~np.all(np.isfinite(y), axis=1)))
        raise NumericalError("Rodas4P gave a non-finite state", time_s=float(t_eval[bad]))
    x = y[:, : plant.n]
    out: dict[str, np.ndarray] = {"t": t_eval, "x": x}
    out["pump_work"], out["loss_work"], out["tank_work"] = y[:, -3], y[:, -2], y[:, -1]
    g = kernel.kernel.outputs(t_eval, y)
    na, nv = kernel.n_act, len(circ.valve_names)
    for name, col in zip(circ.valve_names, g[:, -nv:].T, strict=True):
        # The reference checks each call; here the commands at the output times.
        bad = np.flatnonzero(~(np.abs(col) <= 1.0))
        if bad.size:
            raise InputError(
                f"command of valve {name!r} at t = {t_eval[bad[0]]:g} s",
                "a value in [-1, 1] (the spool's stroke)",
                float(col[bad[0]]),
            )
    out["efforts"] = g[:, :na]
    for i, key in enumerate(kernel.output_names[na : -1 - nv]):
        out[key] = g[:, na + i]
    out["mechanical_losses"] = g[:, -1 - nv]
    xh = x[:, off:].T
    if kernel.crane:
        q, v = x[:, :6], x[:, 6:12]
        s = [
            tri.length(q[:, tri.joint_index]) - c.retracted_length_m
            for c, tri in zip(circ.cylinders, plant.triangles, strict=True)
        ]
        stored = plant.system.batch_energies(q, v)["total"]
    else:
        s = [x[:, 0]]
        m, g0 = plant.mass_kg, plant.gravity_m_s2
        stored = 0.5 * m * x[:, 1] ** 2 + m * g0 * x[:, 0]
    e = circ.energy(xh, s)
    out["energy"] = stored + e["oil"] + e["end_stops"]
    for k, p in circ.pressures(xh, s).items():
        out[f"pressure.{k}"] = p
    out["nfev"], out["njev"] = np.array(run["nfev"]), np.array(run["njev"])
    out["steps"], out["rejected"] = np.array(run["steps"]), np.array(run["rejected"])
    out["integrator"] = np.array("Rodas4P")
    return out
