"""The crane moved by oil.

:mod:`.parameters` (one dataclass per component: oil, pump, relief, 4/3 valves, cylinders,
anti-cavitation and counterbalance valves, slew motor) read by :mod:`.loader` from
``models/crane_hydraulics.toml``; :mod:`.circuit` (the circuit's state equations, node by
node); :mod:`.plants` (a cylinder bench and the crane driven by the circuit); :mod:`.solve`
(their stiff solve); :mod:`.kernel` (the drive compiled with its exact Jacobian);
:mod:`.chamber` (an oil volume as a bond-graph element, for :mod:`bgcrane.graphs.hydraulic`);
:mod:`.bodies` (the oil's forces on cylinders that are bodies in a loop model);
:mod:`.cylinder_study` (what the cylinders' masses change). Imports the control floor and
everything below it.

Conventions: gauge pressures against the tank; flows are standard-volume flows ṁ/ρ₀ [m³/s]
and a chamber's state is its oil volume at tank pressure x [m³] (:mod:`bgcrane.laws.oil`); the
effort that does work on a flow is the work pressure p̃ = β(1 − e^{−p/β}), so that orifice
losses, pump power and leakage are p̃ differences times flows, and the balance closes exactly.
A cylinder's piston position is s = L(θ) − L_retracted [m] (0 … stroke), its force F [N]
pushes (extends) for F > 0, as the actuator forces of :class:`bgcrane.crane.system.CraneSystem`.
"""
