"""Bond-graph elements: the one-ports (sources, R, C, I, Df, the modulated C), the IC-field
and the junctions, with what their equations read (:class:`Env`) and write (:class:`Equation`).
The two-ports are :mod:`.two_ports`, the bonds and the graph :mod:`.graph`, the values the
equations run on :mod:`.arithmetic`."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from bgcrane.bondgraph.arithmetic import is_traced, solve
from bgcrane.errors import CausalityError, DifferentialIndexError, InputError

if TYPE_CHECKING:
    from bgcrane.bondgraph.graph import BondGraph

__all__ = [
    "MSE",
    "MSF",
    "C",
    "Df",
    "Element",
    "Env",
    "Equation",
    "I",
    "ICField",
    "ModulatedC",
    "OneJunction",
    "R",
    "Se",
    "Sf",
    "Var",
    "ZeroJunction",
    "as_values",
    "derivative_output",
    "scalar",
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
        :class:`~bgcrane.bondgraph.traced.TracedDynamics`."""
        return system


class _InputGuard(Env):
    """The Env of the eliminated elements' inputs: reading an input signal there is refused
    (its derivative is not known: inputs are held per step)."""

    def __init__(self, *args: Any, graph: str, dependent: list[str]):
        super().__init__(*args)
        self._where = (graph, dependent)

    def input(self, name: str) -> np.ndarray:
        graph, dependent = self._where
        raise DifferentialIndexError(
            f"graph {graph!r}: the input of {', '.join(dependent)} (derivative causality) reads "
            f"the input signal {name!r}, whose time derivative is not known (inputs are held "
            "per step): make that source a function of time or of the states, or give the "
            "element integral causality"
        )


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
    #: whether the bonds on its ports must point into it (power in): the storage and
    #: dissipating elements (R, C, I, IC-fields, a modulated C, any element that says so);
    #: :meth:`~bgcrane.bondgraph.BondGraph.check` holds a graph to it.
    power_in: ClassVar[bool] = False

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
    power_in = True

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
    power_in = True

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
    power_in = True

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
    power_in = True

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
    power_in = True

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
