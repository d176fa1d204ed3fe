"""bgcrane.hydraulics.bodies: the hydraulic drive acting between barrel and rod of the cylinder
bodies. At zero cylinder mass the plant is bgcrane.hydraulics.plants.HydraulicCrane (the forces act
where the massless cylinders put them, the slides read the triangles' piston positions); with
the equipment's masses the oil holds the cylinders' weight moment on top."""

from __future__ import annotations

import numpy as np
import pytest

from bgcrane.control.lift import HYDRAULIC_START, hydraulic_lift_commands
from bgcrane.crane.cylinder_bodies import CylinderTree, crane_cylinders_path
from bgcrane.crane.cylinders import cylinder_moment_arms
from bgcrane.crane.system import CraneSystem
from bgcrane.hydraulics import bodies as hb
from bgcrane.hydraulics.cylinder_study import LoopCrane, MtfCrane
from bgcrane.hydraulics.plants import HydraulicCrane
from bgcrane.hydraulics.solve import simulate
from bgcrane.rigid.loops import LoopModel

SEED = 20261224
#: Crane poses of the checks: within crane.urdf's joint ranges, where the triangles and the
#: loops are regular.
LO = np.array([-np.pi, -0.1, -2.3])
HI = np.array([np.pi, 1.2, 0.2])
#: The crane.xml keyframe's home (luff 0.6, knuckle −0.6 rad) and the lift's start.
POSES = [(0.0, 0.6, -0.6), HYDRAULIC_START]


@pytest.fixture(scope="module")
def parts():
    mtf = MtfCrane()
    loop = LoopModel.from_mjcf(crane_cylinders_path())
    tree = CylinderTree(equipment=mtf.equipment)
    return mtf, loop, tree


@pytest.fixture(scope="module")
def plants(parts):
    mtf, loop, tree = parts

    def plant(s):
        red = hb.ReducedLoopModel(s, crane=mtf.crane, equipment=mtf.equipment, loop=loop, tree=tree)
        return hb.HydraulicBodyCrane(reduced=red)

    massless = HydraulicCrane(CraneSystem(mtf.crane, mtf.equipment, wire_semantics="physical"))
    return {"mtf": massless, "s0": plant(0.0), "s1": plant(1.0)}


def _states(count):
    rng = np.random.default_rng(SEED)
    return rng.uniform(LO, HI, (count, 3)), rng.uniform(-0.3, 0.3, (count, 3))


def test_slide_reads_the_triangles_piston_position(plants):
    """s = x_stroke + L₀ − L_retracted from the slide equals the triangle's L(θ) − L_retracted
    at every consistent state, and ṡ = ẋ_stroke equals dL/dθ θ̇. Both are the same pin-to-pin
    distance by two routes (the tree's closure and the law of cosines): a few ulps of the
    ~5 m lengths (measured ≤ 9e-16 m, 3e-16 m/s), so 1e-13 (100 ulps) bounds them."""
    p = plants["s1"]
    for q, v in zip(*_states(40), strict=True):
        x = np.r_[q, np.zeros(3)]
        xd = np.r_[v, np.zeros(3)]
        s, sd = p.pistons(x, xd)
        s_tri, sd_tri = p.triangle_pistons(x, xd)
        np.testing.assert_allclose(s, s_tri, rtol=0, atol=1e-13)
        np.testing.assert_allclose(sd, sd_tri, rtol=0, atol=1e-13)
        # and the slide's is the tree's own coordinate, closing the loop
        xt, _ = p.reduced.tree_state(q, v)
        assert np.max(np.abs(p.reduced.loop.residual(xt))) < 1e-12


def test_forces_on_the_slides_are_the_triangles_moment_arms(plants):
    """Tᵀ S (slew torque on its joint, each cylinder's force on its slide) is the triangles'
    T(θ): the slide's virtual displacement is dL. Round-off of the null-space solve on entries
    of ~3 m (measured ≤ 4e-15): 1e-12."""
    p, mtf = plants["s1"], plants["mtf"]
    for q in _states(40)[0]:
        np.testing.assert_allclose(
            p.system.transformer(q), mtf.system.transformer(q), rtol=0, atol=1e-12
        )


def test_reduction_equals_the_cylinder_studys(parts, plants):
    """The reduced M and h of ReducedLoopModel (crane closed form + compiled tree kernels)
    are bgcrane.hydraulics.cylinder_study.LoopCrane's (the generic Model throughout) at s = 1: two
    evaluations of one sum in different orders: measured ≤ 7e-16 of the largest entry (up to
    5e6), so 1e-13 (a few hundred ulps) bounds it."""
    mtf, loop, tree = parts
    red = plants["s1"].reduced
    ref = LoopCrane(1.0, loop=loop, mtf=mtf, tree=tree)
    for q, v in zip(*_states(10), strict=True):
        m_ref, h_ref, b_ref = ref.reduced(q, v)
        np.testing.assert_allclose(red.mass_matrix(q), m_ref, rtol=0, atol=1e-13 * abs(m_ref).max())
        np.testing.assert_allclose(
            red.nonlinear_effects(q, v), h_ref, rtol=0, atol=1e-13 * abs(h_ref).max()
        )
        np.testing.assert_allclose(red.effort_map(q), b_ref, rtol=0, atol=1e-12)


def test_massless_bodies_give_the_hydraulic_cranes_rates(plants):
    """At s = 0 the plant's Ẋ is HydraulicCrane's at random states of the circuit and the
    crane: the reduced M, h are the crane's exactly, so only round-off of the slides' s, ṡ
    and of Tᵀ S remains (measured ≤ 3e-14 of each block's largest rate); 1e-11."""
    base, p0 = plants["mtf"], plants["s0"]
    x0 = base.holding_state(HYDRAULIC_START, supply_pa=base.hydraulics.pump.compensator_pressure_pa)
    rng = np.random.default_rng(SEED)
    for t in (0.7, 2.0, 5.0, 9.0):
        x = x0.copy()
        x[:3] += 0.1 * rng.standard_normal(3)
        x[6:9] += 0.1 * rng.standard_normal(3)
        x[12:] *= 1.0 + 1e-3 * rng.standard_normal(x.size - 12)
        u = hydraulic_lift_commands(t)
        r_ref, r = base.rhs(t, x, u), p0.rhs(t, x, u)
        for block in (slice(0, 6), slice(6, 12), slice(12, None)):
            scale = np.max(np.abs(r_ref[block]))
            np.testing.assert_allclose(r[block], r_ref[block], rtol=0, atol=1e-11 * scale)


def _cylinder_weight_moment(crane, equipment, theta):
    """∂V/∂θ [N m] of the barrels' and rods' weight at θ, from the equipment's masses and
    COM offsets alone: barrel COM at c_b from the base mount along the cylinder's axis e, rod
    COM at c_r from the rod mount back along it, V = −Σ m g⃗ · c; ∂c/∂θ from the mounts' point
    Jacobians, de/dθ = (I − e eᵀ)(J_rod − J_base)/L."""
    g = crane.gravity_m_s2
    tau = np.zeros(crane.dof)
    for cyl in equipment.cylinders.values():
        pb = crane.point_position(theta, cyl.base_link, cyl.base_point_m)
        pr = crane.point_position(theta, cyl.rod_link, cyl.rod_point_m)
        jb = crane.point_jacobian(theta, cyl.base_link, cyl.base_point_m)
        jr = crane.point_jacobian(theta, cyl.rod_link, cyl.rod_point_m)
        d = pr - pb
        length = np.linalg.norm(d)
        e = d / length
        de = (np.eye(3) - np.outer(e, e)) @ (jr - jb) / length
        j_barrel = jb + cyl.barrel_com_from_base_m * de
        j_rod = jr - cyl.rod_com_from_rod_end_m * de
        tau -= cyl.barrel_mass_kg * (j_barrel.T @ g) + cyl.rod_mass_kg * (j_rod.T @ g)
    return tau


@pytest.mark.parametrize("theta", POSES)
def test_real_masses_hold_the_cylinders_weight_moment(parts, plants, theta):
    """The piston-side holding pressure with steel cylinders exceeds the massless one by
    ΔF / A_A, ΔF = (∂V_cyl/∂θ)_j / (dL/dθ)_j, the cylinders' weight moment computed here from
    the equipment file (the payload hangs still in both: the same wire tension). At s = 0 the
    holding pressures are HydraulicCrane's (the same sums, measured equal to the last bit).
    The loop model's difference of two ~5e6 N m torques carries ~1e-16 relative round-off per
    operation, a few 1e-9 N m, i.e. ~1e-7 Pa on the pressure (measured ≤ 1.1e-7 Pa at both
    poses); 1e-4 Pa (6e-11 of the 1.6-1.7 MPa boom difference) bounds it with room."""
    mtf, _, _ = parts
    theta = np.asarray(theta, float)
    ref = hb.holding_pressures_pa(plants["mtf"], theta)
    p0 = hb.holding_pressures_pa(plants["s0"], theta)
    p1 = hb.holding_pressures_pa(plants["s1"], theta)
    moment = _cylinder_weight_moment(mtf.crane, mtf.equipment, theta)
    hyd = plants["s1"].hydraulics
    for name, cyl in mtf.equipment.cylinders.items():
        j = mtf.crane.joint_names.index(cyl.joint)
        arms = cylinder_moment_arms(mtf.crane, cyl, theta)
        predicted = moment[j] / arms[j] / hyd.cylinders[name].area_a_m2
        assert abs(p0[name] - ref[name]) <= 1e-6
        assert predicted > 0  # the cylinders' weight loads the piston sides
        assert abs((p1[name] - p0[name]) - predicted) <= 1e-4, (name, p1[name] - p0[name])


#: The short lift of the trajectory tests [s]: the scenario's luff and knuckle valves open
#: from 0.5 s (half-cosine ramps of 0.5 s), so the crane moves for the last half second.
#: (The full 12 s lift takes ~4 min per plant with cylinder bodies: see the module's
#: hydraulic_lift_study for the numbers.)
SHORT_S = 1.0


@pytest.fixture(scope="module")
def short_lift(plants):
    """The scenario's commands for SHORT_S from its holding start: the massless plant, s = 0
    and s = 1 by Radau at rtol 1e-7 (the scenario's), and the massless plant converged
    (compiled Rodas4P at rtol 1e-11; its own error, against rtol 1e-10 on the 12 s lift,
    1.8e-9 rad and ~1 Pa in the chambers) as the reference."""
    from bgcrane.hydraulics import kernel as hydraulic_kernel
    from bgcrane.numerics.compiler import c_compiler

    if c_compiler() is None:
        pytest.skip("the converged reference needs the compiled hydraulic kernel")
    out = {}
    samples = round(SHORT_S * 100) + 1
    for key in ("mtf", "s0", "s1"):
        p = plants[key]
        x0 = p.holding_state(HYDRAULIC_START, supply_pa=p.hydraulics.pump.compensator_pressure_pa)
        out[key] = simulate(p, x0, hydraulic_lift_commands, SHORT_S, samples=samples, rtol=1e-7)
    p = plants["mtf"]
    x0 = p.holding_state(HYDRAULIC_START, supply_pa=p.hydraulics.pump.compensator_pressure_pa)
    out["ref"] = hydraulic_kernel.simulate(
        p, x0, hydraulic_lift_commands, SHORT_S, samples=samples, rtol=1e-11, backend="compiled"
    )
    return out


def test_massless_bodies_reproduce_the_hydraulic_lift(short_lift):
    """s = 0 follows the massless crane's converged trajectory as closely as HydraulicCrane
    itself does at the same rtol: its error against the reference (joints, every oil node's
    pressure) is at most 3 times HydraulicCrane's. Its rates equal HydraulicCrane's to
    round-off, so the two runs differ only by their step sequences; measured on 1 s (and
    1.5 s) the ratio was 0.16-0.85 (0.31-1.1 on the whole 12 s lift, where the two runs at rtol 1e-7
    differ by 5.5e-8 rad and 100 Pa in the cylinders' chambers), hence the factor 3. Where
    HydraulicCrane's error is round-off (the slew lines, shut and at tank until 3 s), the
    floors: 1e-12 rad, 1e-5 Pa (a few ulps of 3e7 Pa)."""
    ref, base, s0 = short_lift["ref"], short_lift["mtf"], short_lift["s0"]
    err_base = np.max(np.abs(base["x"][:, :3] - ref["x"][:, :3]))
    err_s0 = np.max(np.abs(s0["x"][:, :3] - ref["x"][:, :3]))
    assert err_s0 <= 3 * err_base + 1e-12, (err_s0, err_base)
    for key in ref:
        if key.startswith("pressure."):
            err_base = np.max(np.abs(base[key] - ref[key]))
            err_s0 = np.max(np.abs(s0[key] - ref[key]))
            assert err_s0 <= 3 * err_base + 1e-5, (key, err_s0, err_base)


def test_real_masses_lift_later(short_lift):
    """With the cylinders' masses the same valve commands lift the boom less: the piston side
    runs at a higher pressure, so the pressure drop across the valve's meter-in edge, and
    with it the flow, is smaller (on the 12 s lift the luff is 5.8 mrad lower at 4 s). The
    difference (9 % of the rise in 1 s: 5.81 against 6.39 mrad) is far above the runs'
    integrator errors (~1e-8 rad)."""
    s0, s1 = short_lift["s0"], short_lift["s1"]
    rise0 = s0["x"][-1, 1] - s0["x"][0, 1]
    rise1 = s1["x"][-1, 1] - s1["x"][0, 1]
    assert rise0 > 0 and rise1 > 0
    assert rise1 < rise0 - 1e-6


def test_the_compiled_path_falls_back_to_the_reference(plants):
    """The loop reduction runs on numpy only: bgcrane.hydraulics.kernel.simulate must not trace
    the massless crane's mechanics for it. ``compiled`` refuses the plant, ``auto`` runs
    scipy's Radau on the plant's own right-hand side."""
    from bgcrane.errors import InputError
    from bgcrane.hydraulics import kernel as hydraulic_kernel

    p = plants["s1"]
    x0 = p.holding_state(HYDRAULIC_START)
    with pytest.raises(InputError, match="HydraulicBodyCrane"):
        hydraulic_kernel.simulate(p, x0, hydraulic_lift_commands, 0.01, backend="compiled")
    run = hydraulic_kernel.simulate(p, x0, hydraulic_lift_commands, 0.01, samples=3)
    assert str(run["integrator"]) == "Radau"
    np.testing.assert_allclose(run["x"][0], x0)


def test_the_steel_cylinders_energy_balance_closes(short_lift):
    """With the cylinders' masses the stored energy (the reduced Tᵀ M T's kinetic energy, the
    tree's gravity with the cylinders', wire, oil, end stops) changes by the pump's work less
    the losses and the tank's: the reduced model's energy is the one its dynamics conserve.
    The residual is the integrator's error on the work integrals, a few rtol of the works
    (measured on 1 s: 0.041 J of the pump's 124 kJ at s = 1, 0.026 J for HydraulicCrane; on
    the 12 s lift 0.16 J of 2.36 MJ at s = 1, 0.11 J for HydraulicCrane); bound 10 rtol of
    the pump's work."""
    for key in ("mtf", "s1"):
        r = short_lift[key]
        res = (r["energy"] - r["energy"][0]) - (r["pump_work"] - r["loss_work"] - r["tank_work"])
        assert np.max(np.abs(res)) <= 10 * 1e-7 * r["pump_work"][-1], key
