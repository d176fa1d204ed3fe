"""Bond-graph elements, bonds, junctions and the graph that holds them; the values their
equations run on (numbers, tracers and dual numbers: the last section)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from bgcrane.errors import CausalityError, InputError, ModelStructureError, NumericalError
from bgcrane.laws import oil
from bgcrane.numerics.codegen import TRACE_OPS
from bgcrane.numerics.codegen import Var as _Tracer
from bgcrane.numerics.codegen import Vec as _TracerVec

__all__ = [
    "DUAL_OPS",
    "GY",
    "MGY",
    "MSE",
    "MSF",
    "MTF",
    "NUMERIC_OPS",
    "TF",
    "TRACED_OPS",
    "Bond",
    "BondGraph",
    "C",
    "Chamber",
    "Df",
    "Dual",
    "Element",
    "Env",
    "Equation",
    "I",
    "ICField",
    "ModulatedC",
    "NotTraceable",
    "OneJunction",
    "Port",
    "R",
    "Se",
    "Sf",
    "Var",
    "ZeroJunction",
    "derivative_output",
    "is_traced",
    "ops_of",
    "scalar",
    "solve",
]

#: A modulating function: takes the :class:`Env` of the graph, returns an array.
Modulation = Callable[["Env"], Any]


class Env:
    """What a modulating function may read: the states of the storage elements, inputs, time.

    On the reference path the values are numpy arrays (float, or complex for a complex step);
    on the compiled path (:meth:`~bgcrane.bondgraph.StateEquations.compiled`) they are object
    arrays of tracers, and ``traced`` is True: a law then must not cast to float or branch on
    a value (it uses :func:`ops_of`), and reads a model's terms through :meth:`dynamics`.

    Attributes:
        t: time [s].
    """

    #: Whether the values are tracers (the compiled path).
    traced = False

    def __init__(
        self,
        states: dict[str, np.ndarray],
        inputs: dict[str, np.ndarray],
        t: float,
        elements: dict[str, Element],
    ):
        self._states = states
        self._inputs = inputs
        self._elements = elements
        self._memo: dict[Any, Any] = {}
        self.t = t

    def memo(self, key: Any, compute: Callable[[], Any]) -> Any:
        """``compute()`` once per Env (one evaluation of the graph), cached under ``key``."""
        if key not in self._memo:
            self._memo[key] = compute()
        return self._memo[key]

    def state(self, name: str) -> np.ndarray:
        """The whole state vector of the storage element ``name`` (an IC-field gives (θ, p))."""
        try:
            return self._states[name]
        except KeyError:
            raise InputError(
                "name", f"a storage element among {sorted(self._states)}", name
            ) from None

    def displacement(self, name: str) -> np.ndarray:
        """The displacement state of ``name``: θ of an IC-field, q of a C, ∫f of a Df."""
        x = self.state(name)
        el = self._elements[name]
        if isinstance(el, ICField):
            return x[: el.dof]
        return x

    def momentum(self, name: str) -> np.ndarray:
        """The momentum state of ``name``: p of an IC-field or of an I."""
        x = self.state(name)
        el = self._elements[name]
        if isinstance(el, ICField):
            return x[el.dof :]
        return x

    def input(self, name: str) -> np.ndarray:
        """The input signal ``name`` given to the state function (e.g. a joint torque)."""
        try:
            return self._inputs[name]
        except KeyError:
            raise InputError(
                "u", f"a mapping with the input {name!r}", sorted(self._inputs)
            ) from None

    def dynamics(self, system: Any) -> Any:
        """The terms of ``system`` (a :class:`bgcrane.Model`: ``mass_matrix``,
        ``mass_matrix_derivative``, ``gravity_torque``, ``point_jacobian`` at one state) to
        evaluate a law with: the system itself here; on the compiled path its
        :class:`~bgcrane.bondgraph.equations.TracedDynamics`."""
        return system


def as_values(value: Any) -> np.ndarray:
    """``value`` as a float array, or a complex one when it is complex.

    The state equations of a graph with derivative causality differentiate the junction
    structure by complex steps (:mod:`bgcrane.bondgraph.equations`): an imaginary part must
    pass through every element unharmed, never be cast away.
    """
    a = np.asarray(value)
    if a.dtype == object:  # tracers (the compiled path)
        return a
    return a if np.iscomplexobj(a) else a.astype(float)


def scalar(value: Any) -> Any:
    """The one number in ``value`` as a float, or the tracer itself on the compiled path."""
    a = np.asarray(value)
    if a.dtype == object:
        if a.size != 1:
            raise InputError("value", "one number", a.shape)
        return a.reshape(-1)[0]
    return float(a.reshape(()))


def _call(value: Any, env: Env) -> np.ndarray:
    return np.atleast_1d(as_values(value(env) if callable(value) else value))


# ---------------------------------------------------------------------------------------------
# An element's equations under a causality (built by signal_flow.py, or by an element itself)
# ---------------------------------------------------------------------------------------------

#: A variable of the causal graph: (bond index, 'e' for its effort or 'f' for its flow).
Var = tuple[int, str]


@dataclass
class Equation:
    """One output of one element: ``out = fn(values of ins, env, x of the element)``.

    Attributes:
        element: the element's name.
        out: the computed variable, (bond index, 'e' | 'f').
        ins: the variables it reads.
        fn: ``fn(list of input arrays, env) -> array``.
        derivative: True for the output of a storage port in derivative causality (it would
            need the time derivative of its input; such graphs are analysed, not simulated).
    """

    element: str
    out: Var
    ins: list[Var]
    fn: Callable[[list[np.ndarray], Env], np.ndarray]
    derivative: bool = False


def derivative_output(el: Element, bond: Any, out: str) -> Equation:
    """The equation of a storage port in derivative causality: it would output ``out`` of
    ``bond`` from its input's derivative; evaluating it raises CausalityError."""
    return Equation(el.name, (bond.index, out), [], _derivative_fn(el), derivative=True)


def _derivative_fn(el: Element) -> Callable[[list[np.ndarray], Env], np.ndarray]:
    def fn(v: list[np.ndarray], env: Env) -> np.ndarray:
        raise CausalityError(f"{el.label} is in derivative causality: no explicit output")

    return fn


# ---------------------------------------------------------------------------------------------
# Elements
# ---------------------------------------------------------------------------------------------


class Element:
    """Base of every bond-graph element.

    Attributes:
        name: unique name in its graph; used in every report.
        kind: the bond-graph symbol ('Se', 'MSe', 'Sf', 'MSf', 'R', 'C', 'I', 'TF', 'MTF',
            'GY', 'MGY', 'IC', 'Df', '0', '1').
    """

    kind = "?"
    #: names of the ports and their dimensions; junctions have none (ports grow with bonds).
    ports: dict[str, int]
    #: size of the state vector, 0 for non-storage elements.
    state_size = 0
    #: ports of a storage element that SCAP should give integral causality: port -> the input
    #: it prefers ('e' or 'f'); C, I and IC-fields are known to causality without it.
    storage_ports: ClassVar[dict[str, str]] = {}
    #: ports whose causality is fixed: port -> the input they must receive.
    fixed_ports: ClassVar[dict[str, str]] = {}

    def __init__(self, name: str):
        if not isinstance(name, str) or not name:
            raise InputError("name", "a non-empty string", name)
        self.name = name
        self.ports = {}

    def __repr__(self) -> str:
        return f"{self.kind}:{self.name}"

    @property
    def label(self) -> str:
        """The text drawn in a diagram: 'kind:name'."""
        return f"{self.kind}:{self.name}"


class _OnePort(Element):
    def __init__(self, name: str, dim: int):
        super().__init__(name)
        if not isinstance(dim, int | np.integer) or dim < 1:
            raise InputError("dim", "a positive integer", dim)
        self.ports = {"": int(dim)}

    @property
    def dim(self) -> int:
        """Dimension of the (multi)bond."""
        return self.ports[""]


class Se(_OnePort):
    """Effort source: imposes a constant effort (dim,) on its bond.

    Args:
        name: element name.
        effort: the effort, scalar or (dim,) [N, N m, V, ...].
    """

    kind = "Se"

    def __init__(self, name: str, effort: Any):
        self.effort = np.atleast_1d(np.asarray(effort, dtype=float))
        super().__init__(name, self.effort.size)

    def value(self, env: Env) -> np.ndarray:
        """The effort (dim,)."""
        return self.effort


class MSE(_OnePort):
    """Modulated effort source: effort = fn(env), shape (dim,)."""

    kind = "MSe"

    def __init__(self, name: str, fn: Modulation, *, dim: int = 1):
        super().__init__(name, dim)
        self.fn = fn

    def value(self, env: Env) -> np.ndarray:
        """The effort (dim,)."""
        return _call(self.fn, env)


class Sf(_OnePort):
    """Flow source: imposes a constant flow (dim,) on its bond [m/s, rad/s, A, ...]."""

    kind = "Sf"

    def __init__(self, name: str, flow: Any):
        self.flow = np.atleast_1d(np.asarray(flow, dtype=float))
        super().__init__(name, self.flow.size)

    def value(self, env: Env) -> np.ndarray:
        """The flow (dim,)."""
        return self.flow


class MSF(_OnePort):
    """Modulated flow source: flow = fn(env), shape (dim,)."""

    kind = "MSf"

    def __init__(self, name: str, fn: Modulation, *, dim: int = 1):
        super().__init__(name, dim)
        self.fn = fn

    def value(self, env: Env) -> np.ndarray:
        """The flow (dim,)."""
        return _call(self.fn, env)


class R(_OnePort):
    """Resistor (dissipator): linear, e = R f, or nonlinear, e = effort_fn(f, env).

    Args:
        name: element name.
        resistance: scalar, (dim, dim) matrix, or a modulating function of the env returning
            one (a modulated R) [N s/m, N m s/rad, ohm]; None with ``effort_fn``.
        dim: bond dimension.
        invertible: whether the conductance causality f = R⁻¹ e is allowed; False for a
            singular or modulated R that may be singular (it is then given resistance causality
            from the start, like a source).
        effort_fn: a nonlinear resistance law ``(f (dim,), env) -> e (dim,)``; such an R only
            takes resistance causality.
        flow_fn: a nonlinear conductance law ``(e (dim,), env) -> f (dim,)`` (an orifice, a
            relief valve); such an R only takes conductance causality (effort in).
    """

    kind = "R"

    def __init__(
        self,
        name: str,
        resistance: Any = None,
        *,
        dim: int = 1,
        invertible: bool = True,
        effort_fn: Callable[[np.ndarray, Env], np.ndarray] | None = None,
        flow_fn: Callable[[np.ndarray, Env], np.ndarray] | None = None,
    ):
        super().__init__(name, dim)
        given = [v is not None for v in (resistance, effort_fn, flow_fn)]
        if sum(given) != 1:
            raise InputError(
                "resistance/effort_fn/flow_fn",
                "exactly one of them",
                (resistance, effort_fn, flow_fn),
            )
        self.resistance = resistance
        self.effort_fn = effort_fn
        self.flow_fn = flow_fn
        self.invertible = bool(invertible) and effort_fn is None and flow_fn is None

    @property
    def fixed_input(self) -> str | None:
        """The causality a nonlinear R is bound to: 'f' (flow in) for an ``effort_fn``, 'e'
        (effort in) for a ``flow_fn`` (a conductance law such as an orifice's), 'f' for a
        non-invertible linear R; None when either is allowed."""
        if self.flow_fn is not None:
            return "e"
        if not self.invertible:
            return "f"
        return None

    def matrix(self, env: Env) -> np.ndarray:
        """The resistance matrix (dim, dim) of a linear R."""
        if self.effort_fn is not None or self.flow_fn is not None:
            raise InputError("R", "a linear R for matrix()", self.name)
        r = as_values(self.resistance(env) if callable(self.resistance) else self.resistance)
        if r.size == 1:
            return r.reshape(()) * np.eye(self.dim)
        return r.reshape(self.dim, self.dim)

    def effort(self, f: np.ndarray, env: Env) -> np.ndarray:
        """The effort (dim,) for the flow f (dim,) (resistance causality)."""
        if self.effort_fn is not None:
            return np.atleast_1d(as_values(self.effort_fn(f, env)))
        return self.matrix(env) @ f

    def flow(self, e: np.ndarray, env: Env) -> np.ndarray:
        """The flow (dim,) for the effort e (dim,) (conductance causality)."""
        if self.flow_fn is not None:
            return np.atleast_1d(as_values(self.flow_fn(e, env)))
        return solve(self.matrix(env), e)


class C(_OnePort):
    """Capacitor (compliance, spring) with displacement state q (dim,).

    Either linear, e = q / capacitance (scalar or (dim, dim) compliance matrix: e = C⁻¹ q), or
    nonlinear with ``effort_fn(q) -> e`` and ``energy_fn(q) -> stored energy [J]``.
    """

    kind = "C"

    def __init__(
        self,
        name: str,
        capacitance: Any = None,
        *,
        dim: int = 1,
        effort_fn: Callable[[np.ndarray], np.ndarray] | None = None,
        energy_fn: Callable[[np.ndarray], float] | None = None,
    ):
        super().__init__(name, dim)
        if (capacitance is None) == (effort_fn is None):
            raise InputError(
                "capacitance/effort_fn", "exactly one of them", (capacitance, effort_fn)
            )
        if capacitance is not None:
            cm = np.asarray(capacitance, dtype=float)
            cm = cm * np.eye(dim) if cm.size == 1 else cm.reshape(dim, dim)
            self._stiffness = np.linalg.inv(cm)
        else:
            self._stiffness = None
        self.effort_fn = effort_fn
        self.energy_fn = energy_fn
        self.state_size = dim

    def effort(self, q: np.ndarray) -> np.ndarray:
        """The effort (dim,) at displacement q (dim,)."""
        if self._stiffness is not None:
            return self._stiffness @ q
        return np.atleast_1d(as_values(self.effort_fn(q)))

    def energy(self, q: np.ndarray) -> float:
        """Stored energy [J]."""
        if self._stiffness is not None:
            return 0.5 * float(q @ self._stiffness @ q)
        if self.energy_fn is None:
            raise InputError("energy_fn", "a function for a nonlinear C's energy", None)
        return float(self.energy_fn(q))


class I(_OnePort):
    """Inertia with momentum state p (dim,): f = M⁻¹ p, M a scalar or (dim, dim) [kg, kg m^2]."""

    kind = "I"

    def __init__(self, name: str, inertia: Any, *, dim: int = 1):
        super().__init__(name, dim)
        m = np.asarray(inertia, dtype=float)
        self.mass = m * np.eye(dim) if m.size == 1 else m.reshape(dim, dim)
        self._inv = np.linalg.inv(self.mass)
        self.state_size = dim

    def flow(self, p: np.ndarray) -> np.ndarray:
        """The flow (dim,) at momentum p (dim,)."""
        return self._inv @ p

    def energy(self, p: np.ndarray) -> float:
        """Stored kinetic energy ½ pᵀ M⁻¹ p [J]."""
        return 0.5 * float(p @ self._inv @ p)


class Df(_OnePort):
    """Flow detector: imposes zero effort and integrates its flow into a displacement state.

    Used where a modulated element needs a displacement that no storage element holds, e.g. a
    body angle in a Newton-Euler graph.
    """

    kind = "Df"

    def __init__(self, name: str, *, dim: int = 1):
        super().__init__(name, dim)
        self.state_size = dim


class Chamber(Element):
    """A volume of oil: the compressible C of a hydraulic circuit, a C-field that conserves
    energy exactly even when a piston changes its volume.

    The oil has a constant bulk modulus β: ρ = ρ₀ e^{p/β}, p the gauge pressure against the
    tank (where ρ = ρ₀). The state x [m³] is the oil's volume at tank pressure (its mass / ρ₀):
    the integral of the flow on port 'oil', a standard-volume flow ṁ/ρ₀ [m³/s]. The chamber's
    volume V [m³] is a constant, or a function of the env (a cylinder chamber, V = V₀ + A s(θ));
    then the port 'wall' carries V's rate, flow −dV/dt [m³/s] (in when the piston compresses
    the oil) and effort p. With

        p = β ln(x/V),   p̃ = β (1 − V/x),   E = β (V ln(V/x) − V + x) ≥ 0,

    ∂E/∂x = p̃ and ∂E/∂V = −p, so dE/dt = p̃ ẋ + p (−dV/dt): the power in at both ports. The
    effort on 'oil' is p̃ = ρ₀∫₀ᵖ dp'/ρ = β(1 − e^{−p/β}) = p − p²/(2β) + …, the work a pressure
    p does on a standard volume of oil (Bernoulli's ∫dp/ρ); with p·Q on the oil port and a
    volume-dependent capacitance V/β instead, the energy balance does not close (it leaks
    V̇ p²/(2β)). The locked-oil stiffness is −∂p/∂V|ₓ = β/V exactly, at any pressure.

    The builder of a graph must make the wall's flow the rate of ``volume_fn``: a cylinder's
    TF of area A on the piston's rate ṡ, with V = V₀ + A s.

    Args:
        name: element name.
        bulk_modulus_pa: β [Pa] (> 0).
        volume: V [m³], a positive constant (then no 'wall' port) or a function of the env.

    State: (x,) [m³].
    """

    kind = "C"
    state_size = 1

    def __init__(self, name: str, bulk_modulus_pa: float, volume: Any):
        super().__init__(name)
        beta = float(bulk_modulus_pa)
        if not (np.isfinite(beta) and beta > 0):
            raise InputError(f"bulk modulus of {name}", "a positive number [Pa]", bulk_modulus_pa)
        if not callable(volume):
            v = float(volume)
            if not (np.isfinite(v) and v > 0):
                raise InputError(f"volume of {name}", "a positive number [m^3]", volume)
        self.bulk_modulus_pa = beta
        self.volume = volume
        self.ports = {"oil": 1, "wall": 1} if callable(volume) else {"oil": 1}
        self.storage_ports = {"oil": "f"}
        self.fixed_ports = {"wall": "f"} if callable(volume) else {}

    def volume_m3(self, env: Env | None) -> float:
        """V [m³] in ``env`` (computed once per evaluation)."""
        if not callable(self.volume):
            return float(self.volume)
        v = env.memo(("V", self.name), lambda: scalar(self.volume(env)))
        if env.traced:  # no branch on a traced value: a volume <= 0 gives NaN (log), checked
            return v  # on the states of the compiled rollout
        if not v > 0:
            raise NumericalError(
                f"chamber {self.name}: volume {v:.6g} m^3 is not positive (a piston beyond its "
                "end stop into the dead volume)",
                time_s=env.t,
            )
        return v

    def pressure(self, x: float, volume_m3: float) -> float:
        """p = β ln(x/V) [Pa] at state x [m³] and volume V [m³] (:mod:`bgcrane.laws.oil`)."""
        return oil.pressure_pa(x, volume_m3, self.bulk_modulus_pa)

    def work_pressure(self, x: float, volume_m3: float) -> float:
        """p̃ = β (1 − e^{−p/β}) [Pa], the effort on 'oil'."""
        return oil.work_pressure_pa(self.pressure(x, volume_m3), self.bulk_modulus_pa)

    def energy(self, x: float, volume_m3: float) -> float:
        """E = β (V ln(V/x) − V + x) [J]."""
        return oil.chamber_energy_j(x, volume_m3, self.bulk_modulus_pa)

    def causal_equations(self, graph: BondGraph, analysis: Any) -> tuple[list, list]:
        """The efforts out of both ports from the state and the volume; ẋ is the oil's flow."""
        b_oil = graph.bond_at(self, "oil")
        if analysis.receives(b_oil, self) != "f":
            return [derivative_output(self, b_oil, "f")], None

        def x_of(env: Env) -> float:
            if env.traced:  # as volume_m3: x <= 0 gives NaN
                return env.state(self.name)[0]
            x = float(env.state(self.name)[0])
            if not x > 0:
                raise NumericalError(
                    f"chamber {self.name}: oil content {x:.6g} m^3 is not positive", time_s=env.t
                )
            return x

        eqs = [
            Equation(
                self.name,
                (b_oil.index, "e"),
                [],
                lambda v, env: np.array([self.work_pressure(x_of(env), self.volume_m3(env))]),
            )
        ]
        if "wall" in self.ports:
            b_wall = graph.bond_at(self, "wall")
            eqs.append(
                Equation(
                    self.name,
                    (b_wall.index, "e"),
                    [],
                    lambda v, env: np.array([self.pressure(x_of(env), self.volume_m3(env))]),
                )
            )
        return eqs, [(b_oil.index, "f")]


class ModulatedC(Element):
    """A C whose displacement is a function of the env rather than a state of its own: an end
    stop on a piston whose position the joint angles set, s = s(θ).

    Port '' receives the flow ṡ (the builder makes it the rate of ``displacement``) and
    returns the effort e = U'(s) [N]; the energy U(s) [J] changes by e ṡ: power in.

    Args:
        name: element name.
        displacement: function of the env returning s (scalar).
        effort_fn: U'(s) -> e.
        energy_fn: U(s) -> [J].
    """

    kind = "MC"

    def __init__(
        self,
        name: str,
        displacement: Callable[[Env], Any],
        effort_fn: Callable[[float], float],
        energy_fn: Callable[[float], float],
    ):
        super().__init__(name)
        self.displacement = displacement
        self.effort_fn = effort_fn
        self.energy_fn = energy_fn
        self.ports = {"": 1}
        self.fixed_ports = {"": "f"}

    def causal_equations(self, graph: BondGraph, analysis: Any) -> tuple[list, None]:
        """The effort U'(s(env))."""
        (b,) = graph.bonds_of(self)
        return [
            Equation(
                self.name,
                (b.index, "e"),
                [],
                lambda v, env: np.array([_effort(self.effort_fn(scalar(self.displacement(env))))]),
            )
        ], None


def _effort(value: Any) -> Any:
    return value if is_traced(value) else float(value)


class _TwoPort(Element):
    """A two-port with a modulus (a constant matrix or a function of the env): the common
    part of :class:`MTF` and :class:`MGY`.

    Args:
        name: element name.
        modulus: a (dim_b, dim_a) matrix (or scalar), or a modulating function of the env.
        dims: (dim_a, dim_b).
        invertible: whether the causality that needs the modulus's inverse is allowed; by
            default True only for a constant, square, non-singular modulus.
    """

    def __init__(
        self,
        name: str,
        modulus: Any,
        *,
        dims: tuple[int, int] = (1, 1),
        invertible: bool | None = None,
    ):
        super().__init__(name)
        da, db = (int(d) for d in dims)
        if da < 1 or db < 1:
            raise InputError("dims", "two positive integers", dims)
        self.ports = {"a": da, "b": db}
        self.modulus = modulus
        if invertible is None:
            invertible = (
                not callable(modulus) and da == db and abs(np.linalg.det(self.matrix(None))) > 0
            )
        if invertible and da != db:
            raise InputError("invertible", "False for a non-square modulus", invertible)
        self.invertible = bool(invertible)

    def matrix(self, env: Env | None) -> np.ndarray:
        """The modulus (dim_b, dim_a), computed once per evaluation of the graph."""
        if env is not None and callable(self.modulus):
            return env.memo((self.kind, self.name), lambda: self._matrix(env))
        return self._matrix(env)

    def _matrix(self, env: Env | None) -> np.ndarray:
        t = as_values(self.modulus(env) if callable(self.modulus) else self.modulus)
        da, db = self.ports["a"], self.ports["b"]
        if t.size == 1 and da == db:
            return t.reshape(()) * np.eye(da)
        if t.shape != (db, da):
            raise InputError(f"modulus of {self.name}", f"shape ({db}, {da})", t.shape)
        return t


class MTF(_TwoPort):
    """(Modulated, multiport) transformer between port 'a' (dim_a,) and port 'b' (dim_b,).

    Flow relation f_b = T f_a with T of shape (dim_b, dim_a); the effort relation follows from
    power conservation: e_a = ±Tᵀ e_b (+ when power passes through, one bond in and one out).

    Args:
        name: element name.
        modulus: a (dim_b, dim_a) matrix (or scalar), or a modulating function of the env.
        dims: (dim_a, dim_b).
        invertible: whether the inverse causality (flow into b, effort into a) is allowed; by
            default True only for a constant, square, non-singular modulus.
    """

    kind = "MTF"


class TF(MTF):
    """Constant scalar transformer: f_b = n f_a, e_a = ±n e_b."""

    kind = "TF"

    def __init__(self, name: str, ratio: float):
        super().__init__(name, float(ratio), dims=(1, 1))


class MGY(_TwoPort):
    """(Modulated, multiport) gyrator between port 'a' and port 'b' (both (dim,)): an effort
    at one port is proportional to the flow at the other, e_b = G f_a and e_a = ±Gᵀ f_b (+ when
    power passes through, one bond in and one out), so e_a·f_a = e_b·f_b: power conserving.
    A DC motor (voltage and current against torque and speed, G = the motor constant), a
    gyroscope, a hydraulic pump seen from its shaft as a pressure-to-torque relation.

    Causality: both ports receive flow (the impedance form above) or, when G is invertible,
    both receive effort (the admittance form, f_a = G⁻¹ e_b and f_b = ±G⁻ᵀ e_a).

    Args:
        name: element name.
        modulus: a (dim, dim) matrix (or scalar), or a modulating function of the env.
        dim: the ports' dimension.
        invertible: whether the admittance causality is allowed; by default True only for a
            constant non-singular modulus.
    """

    kind = "MGY"

    def __init__(self, name: str, modulus: Any, *, dim: int = 1, invertible: bool | None = None):
        super().__init__(name, modulus, dims=(dim, dim), invertible=invertible)


class GY(MGY):
    """Constant scalar gyrator: e_b = r f_a, e_a = ±r f_b (r [effort per flow across
    domains, e.g. N m/A = V s/rad for a DC motor])."""

    kind = "GY"

    def __init__(self, name: str, ratio: float):
        super().__init__(name, float(ratio), dim=1)


class ICField(Element):
    """The IC-field of seed section 3.1: a two-port field storing the kinetic co-energy.

    Port 'p' is the inertial port (state p = M(θ) θ̇, flow out θ̇ = M⁻¹ p); port 'q' the
    capacitive port (state θ, effort out ∂H/∂θ = -½ θ̇ᵀ (∂M/∂θ_k) θ̇). Both ports sit on one
    1-junction with the generalized forces E, which gives ṗ = ∂L/∂θ + E (Lagrange in
    Hamiltonian form). Gravity stays outside, as an Se/MTF pair.

    Args:
        name: element name.
        system: an object with ``dof``, ``mass_matrix(q)`` (n, n) [kg m^2] and
            ``mass_matrix_derivative(q)`` (n, n, n), [k, i, j] = ∂M_ij/∂q_k.

    State: (θ, p), shape (2n,).
    """

    kind = "IC"

    def __init__(self, name: str, system: Any):
        super().__init__(name)
        self.system = system
        self.dof = int(system.dof)
        self.ports = {"p": self.dof, "q": self.dof}
        self.state_size = 2 * self.dof

    def velocity(self, x: np.ndarray) -> np.ndarray:
        """θ̇ = M(θ)⁻¹ p (n,) from the state (θ, p)."""
        n = self.dof
        return np.linalg.solve(self.system.mass_matrix(x[:n]), x[n:])

    def effort_q(self, x: np.ndarray) -> np.ndarray:
        """∂H/∂θ (n,) = -½ θ̇ᵀ (∂M/∂θ_k) θ̇ at the state (θ, p)."""
        n = self.dof
        v = self.velocity(x)
        dm = np.asarray(self.system.mass_matrix_derivative(x[:n]))
        return -0.5 * np.einsum("kij,i,j->k", dm, v, v)

    def outputs(self, env: Env) -> tuple[np.ndarray, np.ndarray]:
        """(θ̇, ∂H/∂θ) at the IC-field's state in ``env``, computed once per evaluation."""

        def compute() -> tuple[np.ndarray, np.ndarray]:
            x = env.state(self.name)
            n = self.dof
            system = env.dynamics(self.system)
            v = solve(system.mass_matrix(x[:n]), x[n:])
            dm = np.asarray(system.mass_matrix_derivative(x[:n]))
            return v, -0.5 * np.einsum("kij,i,j->k", dm, v, v)

        return env.memo(("IC", self.name), compute)

    def energy(self, x: np.ndarray) -> float:
        """Stored kinetic energy H = ½ pᵀ M⁻¹ p [J]."""
        return 0.5 * float(x[self.dof :] @ self.velocity(x))


class _Junction(Element):
    def __init__(self, name: str):
        super().__init__(name)


class ZeroJunction(_Junction):
    """0-junction: common effort, flows sum to zero (signed by power direction)."""

    kind = "0"


class OneJunction(_Junction):
    """1-junction: common flow, efforts sum to zero (signed by power direction)."""

    kind = "1"


# ---------------------------------------------------------------------------------------------
# Bonds and the graph
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Port:
    """One end of a bond: an element and the name of its port ('' for one-ports/junctions)."""

    element: Element
    name: str = ""

    def __str__(self) -> str:
        return f"{self.element.name}.{self.name}" if self.name else self.element.name


@dataclass(eq=False)
class Bond:
    """A power bond; the half-arrow points from ``tail`` to ``head`` (positive power).

    Attributes:
        index: position in the graph's bond list.
        name: bond name (default 'b<index>').
        tail: the port power leaves.
        head: the port power enters.
        dim: dimension of the (multi)bond.
    """

    index: int
    name: str
    tail: Port
    head: Port
    dim: int
    meta: dict = field(default_factory=dict)

    def __str__(self) -> str:
        return f"{self.name}: {self.tail} -> {self.head}"

    def end(self, element: Element) -> str:
        """'head' or 'tail': the end of this bond that is at ``element``."""
        if self.head.element is element:
            return "head"
        if self.tail.element is element:
            return "tail"
        raise InputError("element", f"an end of bond {self.name}", element.name)

    def port_at(self, element: Element) -> Port:
        """The port of this bond at ``element``."""
        return self.head if self.end(element) == "head" else self.tail


class BondGraph:
    """A bond graph: named elements joined by power bonds.

    Args:
        name: the graph's name (used in reports and file names).
        description: one line saying what it models (e.g. the seed figure).

    Example:
        >>> g = BondGraph("rc")
        >>> j = g.add(OneJunction("1"))
        >>> _ = g.connect(g.add(Se("u", 1.0)), j)
        >>> _ = g.connect(j, g.add(R("R", 2.0)))
    """

    def __init__(self, name: str, *, description: str = ""):
        self.name = name
        self.description = description
        self.elements: dict[str, Element] = {}
        self.bonds: list[Bond] = []
        self.positions: dict[str, tuple[float, float]] = {}

    def add(self, element: Element, *, at: tuple[float, float] | None = None) -> Any:
        """Add ``element`` (drawn at ``at`` = (x, y) in a diagram) and return it."""
        if not isinstance(element, Element):
            raise InputError("element", "a bond-graph Element", type(element).__name__)
        if element.name in self.elements:
            raise InputError("element", "a name not yet in the graph", element.name)
        self.elements[element.name] = element
        if at is not None:
            self.positions[element.name] = (float(at[0]), float(at[1]))
        return element

    def _port(self, end: Any, which: str) -> Port:
        el, pname = end if isinstance(end, tuple) else (end, "")
        if isinstance(el, str):
            el = self.elements.get(el)
        if el is None or self.elements.get(el.name) is not el:
            raise InputError(which, "an element of this graph", end)
        if isinstance(el, _Junction):
            if pname:
                raise InputError(which, "a junction without a port name", end)
            return Port(el, "")
        if pname not in el.ports:
            raise InputError(which, f"a port of {el.name} among {sorted(el.ports)}", pname)
        if any(
            str(b.tail) == str(Port(el, pname)) or str(b.head) == str(Port(el, pname))
            for b in self.bonds
        ):
            raise InputError(which, "a port not yet bonded", str(Port(el, pname)))
        return Port(el, pname)

    def connect(self, tail: Any, head: Any, *, name: str | None = None) -> Bond:
        """Add a bond with power from ``tail`` to ``head`` and return it.

        Args:
            tail: an element (or its name), or (element, port name) for a multi-port element
                ('a'/'b' of an MTF, 'p'/'q' of an IC-field).
            head: likewise.
            name: bond name; default 'b<index>'.
        """
        t = self._port(tail, "tail")
        h = self._port(head, "head")
        dims = {p.element.ports[p.name] for p in (t, h) if not isinstance(p.element, _Junction)}
        if len(dims) > 1:
            raise ModelStructureError(
                self.name,
                f"bond {t} -> {h} joins ports of different dimensions",
                value=sorted(dims),
            )
        if not dims:
            dims = {self._junction_dim(t.element) or self._junction_dim(h.element) or 1}
        dim = dims.pop()
        for p in (t, h):
            if isinstance(p.element, _Junction):
                jd = self._junction_dim(p.element)
                if jd is not None and jd != dim:
                    raise ModelStructureError(
                        self.name,
                        f"junction {p.element.name} has bonds "
                        f"of dimension {jd}; cannot add one of {dim}",
                        element=p.element.name,
                        value=dim,
                    )
        bond = Bond(len(self.bonds), name or f"b{len(self.bonds)}", t, h, dim)
        if any(b.name == bond.name for b in self.bonds):
            raise InputError("name", "a bond name not yet used", bond.name)
        self.bonds.append(bond)
        return bond

    def _junction_dim(self, junction: Element) -> int | None:
        for b in self.bonds_of(junction):
            return b.dim
        return None

    def bonds_of(self, element: Element) -> list[Bond]:
        """The bonds at ``element``, in the order they were added."""
        return [b for b in self.bonds if b.head.element is element or b.tail.element is element]

    def bond_at(self, element: Element, port: str) -> Bond:
        """The bond on port ``port`` of ``element``."""
        for b in self.bonds_of(element):
            if b.port_at(element).name == port:
                return b
        raise ModelStructureError(
            self.name, f"port {element.name}.{port} is not bonded", element=element.name
        )

    def check(self) -> None:
        """Raise ModelStructureError unless every port is bonded and storage bonds point in."""
        for el in self.elements.values():
            if isinstance(el, _Junction):
                if len(self.bonds_of(el)) < 2:
                    raise ModelStructureError(
                        self.name, "a junction needs two bonds or more", element=el.name
                    )
                continue
            for pname in el.ports:
                b = self.bond_at(el, pname)
                if isinstance(el, R | C | I | ICField | Chamber | ModulatedC) and (
                    b.end(el) != "head"
                ):
                    raise ModelStructureError(
                        self.name,
                        "the bond of an R, C, I or IC port must point into it (power in)",
                        element=f"{el.name}.{pname}",
                    )

    @property
    def storage_elements(self) -> list[Element]:
        """Elements with a state (C, I, IC, Df), in the order added."""
        return [e for e in self.elements.values() if e.state_size]


# ---------------------------------------------------------------------------------------------
# The values the equations run on: numbers, tracers and dual numbers
# ---------------------------------------------------------------------------------------------
#
# The element equations (signal_flow.py) and the laws of the graph builders are written once
# and evaluated on three kinds of value: numbers (float or complex numpy arrays: the
# reference path, StateEquations.rhs; complex for the complex-step derivative of an
# eliminated storage element's input); tracers (bgcrane.numerics.codegen.Var in numpy object arrays:
# the compiled path, StateEquations.compiled, evaluates the same equations once on them and
# records straight-line code); and Dual numbers over either (forward-mode derivatives, exact
# to round-off: the compiled path's elimination of derivative causality and the derivatives
# of a model's terms). A law picks its math hooks with ops_of and solves with solve.


class NotTraceable(InputError):
    """A graph's equations cannot be traced into a kernel (an element's law casts to float,
    branches on a value, or solves an algebraic loop): its Python path still works."""

    def __init__(self, graph: str, why: str):
        super().__init__(
            f"graph {graph!r}",
            "equations that trace into a kernel (laws of float arithmetic and the hooks of "
            "bgcrane.bondgraph.ops_of, no algebraic loop); StateEquations.simulate "
            "runs it in Python",
            why,
        )
        self.why = why


class NotAffine(Exception):
    """A value depends nonlinearly on the eliminated outputs z (a product of two of them, a
    hook or a comparison of one): the compiled elimination assumes ẋ affine in z."""


def _is_zero(x) -> bool:
    return not isinstance(x, _Tracer | Dual) and x == 0


def _elements(xs):
    for x in xs:
        if isinstance(x, np.ndarray) and x.dtype == object:
            yield from x.flat
        elif isinstance(x, list | tuple):
            yield from _elements(x)
        else:
            yield x


def is_traced(*xs) -> bool:
    """Whether any of ``xs`` (or of their elements) is a tracer or a dual number."""
    return any(isinstance(x, _Tracer | _TracerVec | Dual) for x in _elements(xs))


# -- dual numbers


class Dual:
    """A value with its derivatives along k directions: v + Σ dᵢ εᵢ (εᵢ εⱼ = 0).

    Arithmetic applies the sum, product and quotient rules; the hooks of :data:`DUAL_OPS` the
    chain rule. The value and the derivatives are floats, complex numbers or tracers, so a
    dual over tracers traces its derivative as code. A numpy array operand is left to numpy
    (``NotImplemented``), which applies the operation element by element.

    Attributes:
        value: v.
        der: (d₁, …, d_k).
    """

    __slots__ = ("der", "value")
    #: Refuse nonlinear operations on a value with a derivative (:class:`Affine`).
    affine = False

    def __init__(self, value, der):
        self.value = value
        self.der = tuple(der)

    def _new(self, value, der) -> Dual:
        return type(self)(value, der)

    def _live(self) -> bool:
        return any(not _is_zero(d) for d in self.der)

    def _nonlinear(self, what: str) -> None:
        if self.affine and self._live():
            raise NotAffine(what)

    def __repr__(self) -> str:
        return f"Dual({self.value!r}, {self.der!r})"

    # -- arithmetic -------------------------------------------------------------------------
    def __add__(self, other):
        if isinstance(other, np.ndarray):
            return NotImplemented
        if isinstance(other, Dual):
            return self._new(
                self.value + other.value,
                (a + b for a, b in zip(self.der, other.der, strict=True)),
            )
        return self._new(self.value + other, self.der)

    def __radd__(self, other):
        if isinstance(other, np.ndarray):
            return NotImplemented
        return self._new(other + self.value, self.der)

    def __sub__(self, other):
        if isinstance(other, np.ndarray):
            return NotImplemented
        if isinstance(other, Dual):
            return self._new(
                self.value - other.value,
                (a - b for a, b in zip(self.der, other.der, strict=True)),
            )
        return self._new(self.value - other, self.der)

    def __rsub__(self, other):
        if isinstance(other, np.ndarray):
            return NotImplemented
        return self._new(other - self.value, (-d for d in self.der))

    def __neg__(self):
        return self._new(-self.value, (-d for d in self.der))

    def __mul__(self, other):
        if isinstance(other, np.ndarray):
            return NotImplemented
        if isinstance(other, Dual):
            if self._live() and other._live():
                self._nonlinear("a product of two values that move with z")
                other._nonlinear("a product of two values that move with z")
            a, b = self.value, other.value
            return self._new(
                a * b, (a * db + da * b for da, db in zip(self.der, other.der, strict=True))
            )
        return self._new(self.value * other, (d * other for d in self.der))

    def __rmul__(self, other):
        if isinstance(other, np.ndarray):
            return NotImplemented
        return self._new(other * self.value, (other * d for d in self.der))

    def __truediv__(self, other):
        if isinstance(other, np.ndarray):
            return NotImplemented
        if isinstance(other, Dual):
            other._nonlinear("a division by a value that moves with z")
            q = self.value / other.value
            return self._new(
                q,
                ((da - q * db) / other.value for da, db in zip(self.der, other.der, strict=True)),
            )
        return self._new(self.value / other, (d / other for d in self.der))

    def __rtruediv__(self, other):
        if isinstance(other, np.ndarray):
            return NotImplemented
        self._nonlinear("a division by a value that moves with z")
        q = other / self.value
        return self._new(q, (-(q * d) / self.value for d in self.der))

    def __pow__(self, c):
        if isinstance(c, Dual | _Tracer | np.ndarray):
            raise InputError("exponent", "a constant (a dual raised to a number)", c)
        if c == 1:
            return self
        self._nonlinear("a power of a value that moves with z")
        return self._new(self.value**c, ((c * self.value ** (c - 1)) * d for d in self.der))

    # -- comparisons (of the values; a branch on one follows the value) ----------------------
    def _compare(self, other, op):
        self._nonlinear("a comparison of a value that moves with z")
        b = other.value if isinstance(other, Dual) else other
        return op(self.value, b)

    def __gt__(self, other):
        return self._compare(other, lambda a, b: a > b)

    def __lt__(self, other):
        return self._compare(other, lambda a, b: a < b)

    def __ge__(self, other):
        return self._compare(other, lambda a, b: a >= b)

    def __le__(self, other):
        return self._compare(other, lambda a, b: a <= b)

    def __bool__(self):
        raise InputError("traced function", "no branch on a dual number", repr(self))

    # -- numpy's ufuncs on object arrays call these ---------------------------------------------
    def cos(self):
        return DUAL_OPS.cos(self)

    def sin(self):
        return DUAL_OPS.sin(self)

    def sqrt(self):
        return DUAL_OPS.sqrt(self)

    def exp(self):
        return DUAL_OPS.exp(self)

    def log(self):
        return DUAL_OPS.log(self)


class Affine(Dual):
    """A :class:`Dual` whose derivatives must stay those of an affine function: a product of
    two values with derivatives, a division by one, a hook or a comparison of one raise
    :class:`NotAffine`."""

    affine = True


def unit_duals(values, cls=Dual) -> list[Dual]:
    """``values[i]`` with the derivative direction e_i: the seeds of ∂/∂values."""
    n = len(values)
    return [cls(v, tuple(1.0 if j == i else 0.0 for j in range(n))) for i, v in enumerate(values)]


# ---------------------------------------------------------------------------- the hooks


class _NumericOps:
    """numpy's functions, for numbers and numeric arrays (floats or complex)."""

    cos = staticmethod(np.cos)
    sin = staticmethod(np.sin)
    tan = staticmethod(np.tan)
    sqrt = staticmethod(np.sqrt)
    exp = staticmethod(np.exp)
    log = staticmethod(np.log)
    expm1 = staticmethod(np.expm1)
    log1p = staticmethod(np.log1p)
    maximum = staticmethod(np.maximum)
    minimum = staticmethod(np.minimum)

    @staticmethod
    def where(cond, a, b):
        """``a`` where ``cond`` else ``b``; a scalar for scalar arguments."""
        out = np.where(cond, a, b)
        return out[()] if out.ndim == 0 else out

    @staticmethod
    def norm(x):
        """|x| of a vector (numpy's ``linalg.norm``)."""
        return np.linalg.norm(x)


#: The hooks on numbers (numpy's).
NUMERIC_OPS = _NumericOps()


def _traced_unary(name: str):
    hook = getattr(TRACE_OPS, name)
    numeric = getattr(np, name)

    def fn(x):
        if isinstance(x, np.ndarray):
            return np.array([fn(e) for e in x.flat], dtype=object).reshape(x.shape)
        if isinstance(x, _Tracer | _TracerVec):
            return hook(x)
        return numeric(x)  # a constant the tracer folded

    return fn


def _traced_where(cond, a, b):
    if isinstance(cond, _Tracer):
        return TRACE_OPS.where(cond, a, b)
    return a if cond else b


def _traced_extremum(hook, numeric):
    def fn(a, b):
        if isinstance(a, _Tracer) or isinstance(b, _Tracer):
            return hook(a, b)
        return numeric(a, b)

    return fn


class _TracedOps:
    """The tracer's hooks (:data:`bgcrane.numerics.codegen.TRACE_OPS`), numpy's on constants."""

    cos = staticmethod(_traced_unary("cos"))
    sin = staticmethod(_traced_unary("sin"))
    tan = staticmethod(_traced_unary("tan"))
    sqrt = staticmethod(_traced_unary("sqrt"))
    exp = staticmethod(_traced_unary("exp"))
    log = staticmethod(_traced_unary("log"))
    expm1 = staticmethod(_traced_unary("expm1"))
    log1p = staticmethod(_traced_unary("log1p"))
    maximum = staticmethod(_traced_extremum(TRACE_OPS.maximum, np.maximum))
    minimum = staticmethod(_traced_extremum(TRACE_OPS.minimum, np.minimum))
    where = staticmethod(_traced_where)

    @staticmethod
    def norm(x):
        """|x| = √(Σ xᵢ²) of a vector."""
        total = 0.0
        for e in np.asarray(x, dtype=object).flat:
            total = total + e * e
        return _TracedOps.sqrt(total)


#: The hooks on tracers.
TRACED_OPS = _TracedOps()


def _base_ops(*xs):
    return TRACED_OPS if any(isinstance(x, _Tracer) for x in xs) else NUMERIC_OPS


def _dual_unary(name: str, rate):
    """The hook ``name`` on a dual: value f(v), derivatives f'(v) d (``rate(v, f(v), ops)``
    gives f'(v))."""

    def fn(x):
        if isinstance(x, np.ndarray):
            return np.array([fn(e) for e in x.flat], dtype=object).reshape(x.shape)
        if not isinstance(x, Dual):
            return getattr(_base_ops(x), name)(x)
        x._nonlinear(f"{name} of a value that moves with z")
        ops = _base_ops(x.value)
        fv = getattr(ops, name)(x.value)
        slope = rate(x.value, fv, ops)
        return x._new(fv, (slope * d for d in x.der))

    return fn


def _dual_where(cond, a, b):
    if isinstance(cond, Dual):
        raise InputError("where", "a condition without derivatives", repr(cond))
    da = a if isinstance(a, Dual) else None
    db = b if isinstance(b, Dual) else None
    if da is None and db is None:
        return _base_ops(cond, a, b).where(cond, a, b)
    k = len((da or db).der)
    cls = type(da or db)
    av, ad = (da.value, da.der) if da is not None else (a, (0.0,) * k)
    bv, bd = (db.value, db.der) if db is not None else (b, (0.0,) * k)
    ops = _base_ops(cond, av, bv)
    value = ops.where(cond, av, bv)
    return cls(value, (_pick(cond, x, y) for x, y in zip(ad, bd, strict=True)))


def _pick(cond, x, y):
    """``x`` if ``cond`` else ``y``, for a derivative."""
    if _is_zero(x) and _is_zero(y):
        return 0.0
    if isinstance(cond, _Tracer):
        return TRACE_OPS.where(cond, x, y)
    return x if cond else y


def _dual_extremum(larger: bool):
    def fn(a, b):
        for x in (a, b):
            if isinstance(x, Dual):
                x._nonlinear("maximum or minimum of a value that moves with z")
        if not isinstance(a, Dual) and not isinstance(b, Dual):
            ops = _base_ops(a, b)
            return ops.maximum(a, b) if larger else ops.minimum(a, b)
        va = a.value if isinstance(a, Dual) else a
        vb = b.value if isinstance(b, Dual) else b
        ops = _base_ops(va, vb)
        value = ops.maximum(va, vb) if larger else ops.minimum(va, vb)
        # the derivatives of the argument selected (numpy's rule: the first when it wins)
        cond = (va >= vb) if larger else (va <= vb)
        k = len((a if isinstance(a, Dual) else b).der)
        ad = a.der if isinstance(a, Dual) else (0.0,) * k
        bd = b.der if isinstance(b, Dual) else (0.0,) * k
        cls = type(a if isinstance(a, Dual) else b)
        return cls(value, (_pick(cond, x, y) for x, y in zip(ad, bd, strict=True)))

    return fn


class _DualOps:
    """The hooks on :class:`Dual` numbers (the chain rule), over numbers or tracers."""

    cos = staticmethod(_dual_unary("cos", lambda v, f, o: -o.sin(v)))
    sin = staticmethod(_dual_unary("sin", lambda v, f, o: o.cos(v)))
    tan = staticmethod(_dual_unary("tan", lambda v, f, o: 1.0 + f * f))
    sqrt = staticmethod(_dual_unary("sqrt", lambda v, f, o: 0.5 / f))
    exp = staticmethod(_dual_unary("exp", lambda v, f, o: f))
    log = staticmethod(_dual_unary("log", lambda v, f, o: 1.0 / v))
    expm1 = staticmethod(_dual_unary("expm1", lambda v, f, o: f + 1.0))
    log1p = staticmethod(_dual_unary("log1p", lambda v, f, o: 1.0 / (1.0 + v)))
    maximum = staticmethod(_dual_extremum(True))
    minimum = staticmethod(_dual_extremum(False))
    where = staticmethod(_dual_where)

    @staticmethod
    def norm(x):
        """|x| = √(Σ xᵢ²) of a vector."""
        total = 0.0
        for e in np.asarray(x, dtype=object).flat:
            total = total + e * e
        return _DualOps.sqrt(total)


#: The hooks on dual numbers.
DUAL_OPS = _DualOps()


def ops_of(*xs):
    """The math hooks for these arguments (numbers, arrays, tracers or duals, in any nesting of
    lists and object arrays): :data:`DUAL_OPS` if one is a :class:`Dual`, the tracer's if one
    is traced, else numpy's (:data:`NUMERIC_OPS`, which keeps a complex step's imaginary
    part). Each has ``cos sin tan sqrt exp log expm1 log1p maximum minimum where norm``."""
    kind = NUMERIC_OPS
    for x in _elements(xs):
        if isinstance(x, Dual):
            return DUAL_OPS
        if isinstance(x, _Tracer | _TracerVec):
            kind = TRACED_OPS
    return kind


# ---------------------------------------------------------------------------- linear solve


def solve(a, b):
    """x with a x = b: numpy's LU solve on numbers; on traced values (an object array) Gaussian
    elimination in scalar arithmetic, the pivot chosen by the structure: the largest of a
    column's constants, else the first entry that is not a structural zero (for the mass
    matrices and the eliminated inertias' equations, whose leading minors are positive,
    that is the diagonal).

    Args:
        a: (n, n). b: (n,) or (n, k).

    Returns:
        x, the shape of b.
    """
    a = np.asarray(a)
    b = np.asarray(b)
    if a.dtype != object and b.dtype != object:
        return np.linalg.solve(a, b)
    n = a.shape[0]
    if a.shape != (n, n) or b.shape[0] != n:
        raise InputError("solve", f"a square matrix and {n} rows", (a.shape, b.shape))
    vector = b.ndim == 1
    m = [[a[i, j] for j in range(n)] for i in range(n)]
    rhs = [[b[i]] if vector else list(b[i]) for i in range(n)]
    for k in range(n):
        rows = range(k, n)
        column = [m[i][k] for i in rows]
        if all(not isinstance(x, _Tracer | Dual) for x in column):
            p = k + int(np.argmax([abs(x) for x in column]))
            if column[p - k] == 0:
                raise InputError("solve", "a matrix that is not structurally singular", a)
        else:
            p = next((i for i in rows if not _is_zero(m[i][k])), None)
            if p is None:
                raise InputError("solve", "a matrix that is not structurally singular", a)
        if p != k:
            m[k], m[p] = m[p], m[k]
            rhs[k], rhs[p] = rhs[p], rhs[k]
        pivot = m[k][k]
        for i in range(k + 1, n):
            if _is_zero(m[i][k]):
                continue
            f = m[i][k] / pivot
            for j in range(k + 1, n):
                if not _is_zero(m[k][j]):
                    m[i][j] = m[i][j] - f * m[k][j]
            rhs[i] = [r if _is_zero(s) else r - f * s for r, s in zip(rhs[i], rhs[k], strict=True)]
    x: list = [None] * n
    for i in range(n - 1, -1, -1):
        acc = list(rhs[i])
        for j in range(i + 1, n):
            if not _is_zero(m[i][j]):
                acc = [r - m[i][j] * s for r, s in zip(acc, x[j], strict=True)]
        x[i] = [r / m[i][i] for r in acc]
    out = np.empty((n,) if vector else (n, len(x[0])), dtype=object)
    for i in range(n):
        if vector:
            out[i] = x[i][0]
        else:
            out[i, :] = x[i]
    return out
