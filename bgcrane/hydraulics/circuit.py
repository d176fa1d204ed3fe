"""The circuit's state equations written directly, node by node: pump, relief, 4/3 valves,
cylinders with counterbalance valves and anti-cavitation, slew motor (conventions:
:mod:`bgcrane.hydraulics`; the bond graph of :mod:`bgcrane.graphs.hydraulic` is held to
them)."""

from __future__ import annotations

import math

import numpy as np

from bgcrane.errors import InputError
from bgcrane.hydraulics.parameters import Hydraulics, Valve, check_valve_area
from bgcrane.laws import oil
from bgcrane.numerics.codegen import ops_for

__all__ = [
    "Circuit",
]


class Circuit:
    """The hydraulic circuit's state equations, node by node, and its power flows.

    State (``names``, in this order): the pump line's oil 'pump' [m³]; per cylinder c the
    counterbalance line 'c.line' (if it has a counterbalance valve), the chambers 'c.A' and
    'c.B' [m³]; the slew motor's lines 'slew.A', 'slew.B' [m³]; per valve v the spool's
    position 'v.spool' [m] and rate 'v.spool_rate' [m/s].

    Args:
        hydraulics: the parameters.
        cylinders: the cylinders to include (default all, in the file's order).
        slew: include the slew motor.
    """

    def __init__(self, hydraulics: Hydraulics, cylinders=None, *, slew: bool = True):
        self.h = hydraulics
        names = list(hydraulics.cylinders) if cylinders is None else list(cylinders)
        for c in names:
            if c not in hydraulics.cylinders:
                raise InputError("cylinders", f"names among {sorted(hydraulics.cylinders)}", c)
        self.cylinders = [hydraulics.cylinders[c] for c in names]
        self.motor = hydraulics.slew_motor if slew else None
        self.valves = [hydraulics.valves[c.valve] for c in self.cylinders]
        if self.motor is not None:
            self.valves.append(hydraulics.valves[self.motor.valve])
        self.valve_names = [v.name for v in self.valves]
        st = ["pump"]
        for c in self.cylinders:
            if c.name in hydraulics.counterbalance:
                st.append(f"{c.name}.line")
            st += [f"{c.name}.A", f"{c.name}.B"]
        if self.motor is not None:
            st += ["slew.A", "slew.B"]
        for v in self.valves:
            st += [f"{v.name}.spool", f"{v.name}.spool_rate"]
        self.names = st
        self.index = {n: i for i, n in enumerate(st)}
        self.n = len(st)
        #: The lines the make-up (anti-cavitation) valves refill from the tank.
        self.make_up = []
        if hydraulics.anti_cavitation is not None:
            self.make_up = [f"{c.name}.B" for c in self.cylinders]
            if self.motor is not None:
                self.make_up += ["slew.A", "slew.B"]

    # ------------------------------------------------------------------ volumes and pressures
    def volumes(self, s) -> dict[str, float]:
        """Volume [m³] of every oil node at piston positions s [m] (one per cylinder)."""
        h = self.h
        out = {"pump": h.pump.line_volume_m3}
        for c, si in zip(self.cylinders, s, strict=True):
            if c.name in h.counterbalance:
                out[f"{c.name}.line"] = h.counterbalance[c.name].line_volume_m3
            out[f"{c.name}.A"], out[f"{c.name}.B"] = c.volumes(si)
        if self.motor is not None:
            out["slew.A"] = out["slew.B"] = self.motor.line_volume_m3
        return out

    def pressures(self, xh, s) -> dict[str, float]:
        """Pressure p [Pa] of every oil node at the state xh (n,) and piston positions s
        (floats; or xh (n, k) and s arrays (k,) for k samples at once)."""
        beta = self.h.oil.bulk_modulus_pa
        return {k: oil.pressure_pa(xh[self.index[k]], v, beta) for k, v in self.volumes(s).items()}

    def oil_state(self, pressures: dict[str, float], s) -> np.ndarray:
        """The oil part of a state with the given node pressures [Pa] at piston positions s;
        spools at rest in the centre. Raises InputError for a pressure above the relief
        setting or a node not named."""
        h = self.h
        xh = np.zeros(self.n)
        vols = self.volumes(s)
        for k, vol in vols.items():
            if k not in pressures:
                raise InputError("pressures", f"a pressure for each node {sorted(vols)}", k)
            p = float(pressures[k])
            if not math.isfinite(p) or p > h.relief.full_flow_pressure_pa:
                raise InputError(
                    f"pressures[{k!r}]",
                    f"a pressure at most the relief's full-flow pressure "
                    f"{h.relief.full_flow_pressure_pa} Pa",
                    p,
                )
            xh[self.index[k]] = vol * math.exp(p / h.oil.bulk_modulus_pa)
        return xh

    def commands(self, u) -> list[float]:
        """The valve commands as floats in ``valve_names`` order, each in [-1, 1]."""
        if isinstance(u, dict):
            unknown = sorted(set(u) - set(self.valve_names))
            if unknown:
                raise InputError("valve commands", f"valves among {self.valve_names}", unknown)
            u = [u.get(n, 0.0) for n in self.valve_names]
        u = [float(x) for x in np.asarray(u, dtype=float).reshape(-1)]
        if len(u) != len(self.valves):
            raise InputError("valve commands", f"{len(self.valves)} values", len(u))
        for name, x in zip(self.valve_names, u, strict=True):
            if not (abs(x) <= 1.0):
                raise InputError(
                    f"command of valve {name!r}",
                    "a value in [-1, 1] (the spool's stroke)",
                    x,
                )
        return u

    def check_spools(self, xh) -> None:
        """Raise InputError if a spool lies beyond its stroke."""
        for v in self.valves:
            x = float(xh[self.index[f"{v.name}.spool"]])
            if abs(x) > v.spool_stroke_m * (1.0 + 1e-9):
                raise InputError(
                    f"spool position of valve {v.name!r}",
                    f"|x| at most the stroke {v.spool_stroke_m} m",
                    x,
                )

    # ------------------------------------------------------------------ the equations
    def evaluate(self, xh, s, sdot, omega, u, *, parts: bool = False):
        """The circuit at one instant.

        Args:
            xh: the circuit's state (n,).
            s: piston positions [m], one per cylinder; sdot their rates [m/s].
            omega: the slew joint's rate [rad/s] (ignored without the motor).
            u: valve commands (``valve_names`` order or a dict), each in [-1, 1].
            parts: also return the power flows.

        Returns:
            (ẋh (n,), cylinder forces [N] (one per cylinder, pushing > 0), slew torque on the
            joint [N m], powers or None). Powers [W]: ``pump`` (delivered), the losses
            ``relief``, ``cross_relief`` (the slew motor's), ``pump_leakage``, ``valves``,
            ``counterbalance``, ``anti_cavitation`` (make-up valves), ``leakage``
            (cylinders and motor), ``friction`` (cylinders, motor), ``end_stop_damping``;
            ``oil`` (d/dt of the oil's energy), ``end_stops`` (d/dt of their energy),
            ``tank`` (work into the tank), ``mechanics`` (into the crane); and the spools'
            own ``spool_drive``, ``spool_damping``, ``spool`` (d/dt of their energy); and
            the flows [m³/s] ``flow.pump`` (delivered), ``flow.relief``,
            ``flow.cross_relief`` (the slew's, either way), ``flow.<valve>.supply`` (from
            the pump line into each valve).
        """
        cmd = self.commands(u)
        xh = [float(x) for x in np.asarray(xh, dtype=float).reshape(-1)]
        s = [float(x) for x in s]
        sdot = [float(x) for x in sdot]
        dx, forces, torque, w = self.equations(xh, s, sdot, float(omega), cmd, parts=parts)
        return np.array(dx), np.array(forces), torque, w

    def equations(self, xh, s, sdot, omega, cmd, *, parts: bool = False):
        """:meth:`evaluate` on unchecked values: the circuit's one source, elementwise.

        The arguments are sequences of floats, or of the code generator's tracers (the
        compiled path traces this very function, :func:`bgcrane.numerics.codegen.ops_for` picking
        the math hooks), so it branches on the circuit's structure only, never on a state.

        Args:
            xh: the state (n values). s, sdot: piston positions [m] and rates [m/s].
            omega: the slew joint's rate [rad/s]. cmd: valve commands, ``valve_names`` order.
            parts: also return the power flows.

        Returns:
            (ẋh (list of n), cylinder forces [N] (list), slew torque [N m], powers or None),
            as :meth:`evaluate`.
        """
        h, o = self.h, self.h.oil
        beta = o.bulk_modulus_pa
        vols = self.volumes(s)
        ix = self.index
        ops = ops_for(*xh, *s, *sdot, omega, *cmd)
        p = {k: oil.pressure_pa(xh[ix[k]], v, beta) for k, v in vols.items()}
        pt = {k: oil.work_pressure_pa(v, beta) for k, v in p.items()}
        tank = h.tank_pressure_pa
        pt_t = o.work(tank)
        dx = [0.0] * self.n
        w = dict.fromkeys(
            (
                "pump", "relief", "cross_relief", "pump_leakage", "valves", "counterbalance",
                "anti_cavitation", "leakage", "friction", "end_stop_damping", "end_stops",
                "mechanics", "tank",
            ),
            0.0,
        )  # fmt: skip
        to_tank = 0.0
        pump = h.pump
        q_pump = pump.displacement_ratio(p["pump"] - tank) * pump.displacement_flow_m3_s
        drop_p = pt["pump"] - pt_t
        q_leak = pump.leakage_m3_s_pa * drop_p
        q_rel = h.relief.flow(o, drop_p, tank)
        dx[ix["pump"]] = q_pump - q_leak - q_rel
        flows = {"pump": q_pump, "relief": q_rel, "cross_relief": 0.0}
        w["pump"] = drop_p * q_pump
        w["pump_leakage"] = drop_p * q_leak
        w["relief"] = drop_p * q_rel
        to_tank += q_leak + q_rel - q_pump

        def valve_edges(valve: Valve, a_port: str, b_port: str, command) -> None:
            nonlocal to_tank
            x_v = xh[ix[f"{valve.name}.spool"]]
            a_pa, a_bt, a_pb, a_at = valve.areas(x_v)
            edges = (
                ("pump", a_port, a_pa),
                (b_port, None, a_bt),
                ("pump", b_port, a_pb),
                (a_port, None, a_at),
            )
            for k_, (up, down, area) in enumerate(edges):
                drop = pt[up] - (pt_t if down is None else pt[down])
                q = o.orifice(area, drop)
                dx[ix[up]] -= q
                if down is None:
                    to_tank += q
                else:
                    dx[ix[down]] += q
                w["valves"] += drop * q
                if k_ in (0, 2):
                    flows[f"{valve.name}.supply"] = flows.get(f"{valve.name}.supply", 0.0) + q
            sp, rate = ix[f"{valve.name}.spool"], ix[f"{valve.name}.spool_rate"]
            om = valve.omega_rad_s
            dx[sp] = xh[rate]
            dx[rate] = om * om * (command * valve.spool_stroke_m - xh[sp]) - (
                2.0 * valve.damping_ratio * om * xh[rate]
            )

        forces = []
        k = 0
        for c, si, vi in zip(self.cylinders, s, sdot, strict=True):
            a, b = f"{c.name}.A", f"{c.name}.B"
            cbv = h.counterbalance.get(c.name)
            valve_edges(h.valves[c.valve], f"{c.name}.line" if cbv else a, b, cmd[k])
            k += 1
            if cbv is not None:
                line = f"{c.name}.line"
                drop = pt[line] - pt[a]
                q = o.orifice(cbv.area(drop, p[a], p[b]), drop)
                dx[ix[line]] -= q
                dx[ix[a]] += q
                w["counterbalance"] += drop * q
            drop = pt[a] - pt[b]
            q = c.leakage_m3_s_pa * drop
            dx[ix[a]] -= q
            dx[ix[b]] += q
            w["leakage"] += drop * q
            f_fric = c.viscous_friction_n_s_m * vi
            f_stop = c.stop_force(si)
            f_damp = c.stop_damping(si) * vi
            f = p[a] * c.area_a_m2 - p[b] * c.area_b_m2 - f_fric - f_stop - f_damp
            forces.append(f)
            w["friction"] += f_fric * vi
            w["end_stop_damping"] += f_damp * vi
            w["end_stops"] += f_stop * vi
            w["mechanics"] += f * vi
        torque = 0.0
        if self.motor is not None:
            m = self.motor
            valve_edges(h.valves[m.valve], "slew.A", "slew.B", cmd[k])
            om_m = m.gear_ratio * omega
            q = m.flow_per_rad_m3 * om_m
            drop = pt["slew.A"] - pt["slew.B"]
            q_l = m.leakage_m3_s_pa * drop
            q_r = m.cross_relief.flow(o, drop, 0.0) - m.cross_relief.flow(o, -drop, 0.0)
            dx[ix["slew.A"]] -= q + q_l + q_r
            dx[ix["slew.B"]] += q + q_l + q_r
            t_fric = m.viscous_friction_n_m_s * om_m
            torque = m.gear_ratio * (m.flow_per_rad_m3 * drop - t_fric)
            w["leakage"] += drop * q_l
            w["cross_relief"] += drop * q_r
            flows["cross_relief"] = ops.maximum(q_r, -q_r)  # |q_r|
            w["friction"] += t_fric * om_m
            w["mechanics"] += torque * omega
        ac = h.anti_cavitation
        for node in self.make_up:
            # Closed (zero area, zero flow) up to its cracking drop, so no branch on the sign.
            drop = pt_t - pt[node]
            q = o.orifice(check_valve_area(drop, ac.check_area_m2, ac.cracking_pressure_pa), drop)
            dx[ix[node]] += q
            to_tank -= q
            w["anti_cavitation"] += drop * q
        if not parts:
            return dx, forces, torque, None
        w["tank"] = pt_t * to_tank
        # d/dt of the oil's energy: p̃ ẋ on every node, −p dV/dt on the chambers' walls.
        oil_rate = 0.0
        for k_ in vols:
            oil_rate += pt[k_] * dx[ix[k_]]
        for c, vi in zip(self.cylinders, sdot, strict=True):
            oil_rate -= (p[f"{c.name}.A"] * c.area_a_m2 - p[f"{c.name}.B"] * c.area_b_m2) * vi
        w["oil"] = oil_rate
        sd = sl = se = 0.0
        for v, command in zip(self.valves, cmd, strict=True):
            x_v, r = xh[ix[f"{v.name}.spool"]], xh[ix[f"{v.name}.spool_rate"]]
            sd += v.spring_n_m * command * v.spool_stroke_m * r
            sl += v.damper_n_s_m * r * r
            se += v.spool_mass_kg * r * dx[ix[f"{v.name}.spool_rate"]] + v.spring_n_m * x_v * r
        w["spool_drive"], w["spool_damping"], w["spool"] = sd, sl, se
        for key, value in flows.items():
            w[f"flow.{key}"] = value
        return dx, forces, torque, w

    def energy(self, xh, s) -> dict[str, float]:
        """Stored energies [J]: ``oil`` (all nodes), ``end_stops``, ``spools``, at the state
        xh (n,) and piston positions s (floats; or xh (n, k), s arrays (k,): k samples)."""
        beta = self.h.oil.bulk_modulus_pa
        e_oil = sum(
            oil.chamber_energy_j(xh[self.index[k]], v, beta) for k, v in self.volumes(s).items()
        )
        e_stop = sum(c.stop_energy(si) for c, si in zip(self.cylinders, s, strict=True))
        e_sp = 0.0
        for v in self.valves:
            x_v = xh[self.index[f"{v.name}.spool"]]
            r = xh[self.index[f"{v.name}.spool_rate"]]
            e_sp += 0.5 * v.spool_mass_kg * r * r + 0.5 * v.spring_n_m * x_v * x_v
        return {"oil": e_oil, "end_stops": e_stop, "spools": e_sp}
