"""The static cross-check: native M, C, g, energies, dynamics and Jacobian against Pinocchio."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bgcrane.errors import InputError
from bgcrane.rigid import closed_form
from bgcrane.rigid.model import Model

from ..engines.pinocchio_backend import PinocchioModel
from ..report.figures import slug, static_error_figure
from ..report.html import Figure, Paragraph, Section, Table
from ..results.model_run import CheckResult, ModelRun, RunOptions
from ..results.tolerances import tolerance

__all__ = [
    "ZERO_WHEN_M_CONSTANT",
    "CheckResult",
    "check_table",
    "closed_form_for",
    "m_is_constant",
    "relative_errors",
    "run_static_check",
    "static_stage",
]


def relative_errors(
    native: np.ndarray, reference: np.ndarray, *, fallback_scale: float | None = None
) -> tuple[float, np.ndarray]:
    """Errors relative to the reference's largest norm over the samples.

    Args:
        native: values, shape (samples, ...).
        reference: values, same shape.
        fallback_scale: a physical scale of the quantity, used as a floor of the scale, so
            that a reference that is zero up to round-off (C of a one-joint chain) is not
            compared relative to its round-off.

    Returns:
        (max error, per-sample errors of shape (samples,)), both divided by the scale
        ``max(max_s ||reference_s||_∞, fallback_scale)``.
    """
    native = np.asarray(native, dtype=float)
    reference = np.asarray(reference, dtype=float)
    flat_d = np.abs(native - reference).reshape(native.shape[0], -1)
    flat_r = np.abs(reference).reshape(reference.shape[0], -1)
    scale = max(float(flat_r.max()) if flat_r.size else 0.0, float(fallback_scale or 0.0))
    if scale == 0.0:
        scale = 1.0
    per = flat_d.max(axis=1) / scale
    if not np.all(np.isfinite(per)):
        return float("inf"), per
    return float(per.max()), per


def closed_form_for(model: Model):
    """The closed form matching a model, by its structure, or None.

    Returns:
        A function ``(q, v) -> ClosedForm`` or None when no closed form fits.
    """
    for params, dyn in (
        (closed_form.pendulum_params, closed_form.pendulum_dynamics),
        (closed_form.arm_params, closed_form.arm_dynamics),
        (closed_form.crane_params, closed_form.crane_dynamics),
    ):
        try:
            p = params(model.chain)
        except InputError:  # the structure does not fit this closed form; anything else is a bug
            continue
        return lambda q, v, p=p, dyn=dyn: dyn(p, q, v)
    return None


#: Quantities that vanish identically when M does not depend on q (a one-joint chain about a
#: fixed axis, a prismatic chain): C, C q̇, Ṁ − 2C and the closed-form C compare zero with
#: zero there, so they are left out and the report says so instead of showing a "pass".
ZERO_WHEN_M_CONSTANT = ("C (computeCoriolisMatrix)", "C q̇", "closed-form C", "Ṁ − 2C skew")


def m_is_constant(model: Model, reference, q: np.ndarray, v: np.ndarray) -> bool:
    """True when M does not depend on q, decided by the reference engine (never by the native
    output the checks judge): Pinocchio's Coriolis matrix vanishes at every sample, to 1e-14
    of |M| |q̇| (C(q, q̇) = 0 for every q̇ exactly when every Christoffel symbol, so every
    ∂M/∂q, is zero; a dependence shows at O(1))."""
    if getattr(model, "floating", False):
        return False  # the root's local twist: C ≠ 0 (gyroscopic terms) even where M is constant
    c = np.asarray(reference.coriolis_matrix(q, v))
    scale = float(np.abs(reference.mass_matrix(q)).max()) * float(np.abs(v).max())
    return bool(np.max(np.abs(c)) <= 1e-14 * scale)


def run_static_check(
    model: Model,
    *,
    samples: int = 1000,
    seed: int = 0,
    reference: PinocchioModel | None = None,
    shipped: bool = False,
    skipped: list[str] | None = None,
) -> list[CheckResult]:
    """Compare native quantities with Pinocchio's at seeded random (q, q̇, τ).

    Args:
        model: the native model.
        samples: number of random states.
        seed: seed of ``numpy.random.default_rng``.
        reference: a Pinocchio model of the same URDF (built if None).
        shipped: judge by the bounds measured on the shipped models
            (:meth:`validate.results.tolerances.Tolerance.bound`), else by the general ones.
        skipped: if given, receives the names of the quantities left out because they vanish
            identically for this model (:data:`ZERO_WHEN_M_CONSTANT`).

    Returns:
        One :class:`CheckResult` per quantity, then the closed-form and property checks.
    """
    floating = getattr(model, "floating", False)
    ref = reference or PinocchioModel(model.urdf_path, model.joint_names, floating=floating)
    rng = np.random.default_rng(seed)
    q, v, tau = model.random_state(rng, samples)
    tol = tolerance("static")
    name = model.name
    results: list[CheckResult] = []
    zero = set(ZERO_WHEN_M_CONSTANT) if m_is_constant(model, ref, q, v) else set()
    if skipped is not None:
        skipped.extend(sorted(zero))

    m_nat, m_ref = model.mass_matrix(q), ref.mass_matrix(q)
    m_scale = float(np.abs(m_ref).max())
    v_scale = float(np.abs(v).max())
    c_nat, c_ref = model.coriolis_matrix(q, v), ref.coriolis_matrix(q, v)
    cv_nat = np.einsum("bij,bj->bi", c_nat, v)
    cv_ref = np.einsum("bij,bj->bi", c_ref, v)
    g_ref = ref.gravity_torque(q)
    pairs = [
        ("M (crba)", m_nat, m_ref, None),
        ("C (computeCoriolisMatrix)", c_nat, c_ref, m_scale * v_scale),
        ("C q̇", cv_nat, cv_ref, m_scale * v_scale**2),
        ("g (computeGeneralizedGravity)", model.gravity_torque(q), g_ref, None),
        (
            "C q̇ + g (nonLinearEffects)",
            model.nonlinear_effects(q, v),
            ref.nonlinear_effects(q, v),
            None,
        ),
        ("q̈ (aba)", model.forward_dynamics(q, v, tau), ref.forward_dynamics(q, v, tau), None),
        ("τ (rnea)", model.inverse_dynamics(q, v, tau), ref.inverse_dynamics(q, v, tau), None),
        (
            "kinetic energy",
            model.kinetic_energy(q, v)[:, None],
            ref.kinetic_energy(q, v)[:, None],
            None,
        ),
        (
            "potential energy",
            model.potential_energy(q)[:, None],
            ref.potential_energy(q)[:, None],
            None,
        ),
        (
            f"tip Jacobian ({model.tip_frame})",
            model.frame_jacobian(q, model.tip_frame),
            ref.frame_jacobian(q, model.tip_frame),
            None,
        ),
    ]
    bound = tol.bound(shipped)
    solve_bound, solve_why = conditioned(bound, m_ref, tol.why)
    for label, nat, rf, fallback in pairs:
        if label in zero:
            continue
        err, per = relative_errors(nat, rf, fallback_scale=fallback)
        b, why = (solve_bound, solve_why) if label == "q̈ (aba)" else (bound, tol.why)
        results.append(
            CheckResult(f"{name}/{label} vs pinocchio", "static", err, b, why, err <= b, per)
        )

    cf = None if floating else closed_form_for(model)
    if cf is not None:
        tol_cf = tolerance("closed_form")
        bound_cf = tol_cf.bound(shipped)
        r = cf(q, v)
        for label, a, b, fallback in (
            ("M", r.M, m_nat, None),
            ("C", r.C, c_nat, m_scale * v_scale),
            ("g", r.g, model.gravity_torque(q), None),
            ("V", r.V[:, None], model.potential_energy(q)[:, None], None),
        ):
            if f"closed-form {label}" in zero:
                continue
            err, per = relative_errors(a, b, fallback_scale=fallback)
            results.append(
                CheckResult(
                    f"{name}/closed-form {label} vs generic",
                    "closed_form",
                    err,
                    bound_cf,
                    tol_cf.why,
                    err <= bound_cf,
                    per,
                )
            )

    results.extend(
        property_checks(
            model, q, v, tau, reference=ref, shipped=shipped, skew="Ṁ − 2C skew" not in zero
        )
    )
    return results


def property_checks(
    model: Model,
    q: np.ndarray,
    v: np.ndarray,
    tau: np.ndarray,
    *,
    reference: PinocchioModel,
    shipped: bool = False,
    skew: bool = True,
) -> list[CheckResult]:
    """M positive definite and Ṁ − 2C skew on the native model; Pinocchio's rnea of the
    native aba(τ) gives τ back.

    M's symmetry is not a check: the generic builder forms the upper triangle and mirrors it,
    so it is symmetric by construction; both triangles are compared with Pinocchio's full
    ``crba`` instead. The round trip uses the native forward dynamics and Pinocchio's inverse
    dynamics, so a C replaced by Cᵀ (which a native rnea∘aba would hide) fails it.
    """
    name = model.name
    out = []
    m = model.mass_matrix(q)
    scale = np.abs(m).reshape(len(q), -1).max(axis=1)
    eig = np.linalg.eigvalsh(m)
    ratio = eig[:, 0] / eig[:, -1]
    out.append(
        CheckResult(
            f"{name}/M positive definite",
            "property",
            float(max(0.0, -ratio.min())),
            0.0,
            "Error is max(0, -λmin/λmax): any non-positive eigenvalue fails.",
            bool(ratio.min() > 0.0),
            np.maximum(0.0, -ratio),
            note=f"smallest λmin/λmax = {ratio.min():.3g}",
        )
    )
    if skew:
        # Ṁ by a central difference along the unit direction u = q̇/|q̇| with a step of h
        # [rad]: Ṁ = |q̇| dM/ds, so the error relative to |M||q̇| is ~ ε/h + h², whatever |q̇|.
        # (On a floating base q moves by model.integrate, the root's exponential map.)
        h = 1e-5
        speed = np.maximum(np.linalg.norm(v, axis=1), 1e-300)
        u = v / speed[:, None]
        mdot = model.mass_matrix(model.integrate(q, u, h)) - model.mass_matrix(
            model.integrate(q, u, -h)
        )
        mdot = mdot / (2 * h)
        mdot = mdot * speed[:, None, None]
        n_mat = mdot - 2 * model.coriolis_matrix(q, v)
        sk = np.abs(n_mat + np.swapaxes(n_mat, 1, 2)).reshape(len(q), -1).max(axis=1)
        sk = sk / (scale * speed)
        t = tolerance("skew")
        bound = t.bound(shipped)
        out.append(
            CheckResult(
                f"{name}/Ṁ − 2C skew-symmetric",
                "property",
                float(sk.max()),
                bound,
                t.why,
                bool(sk.max() <= bound),
                sk,
            )
        )
    back = reference.inverse_dynamics(q, v, model.forward_dynamics(q, v, tau))
    err, per = relative_errors(back, tau)
    t = tolerance("rnea_aba")
    bound, why = conditioned(t.bound(shipped), m, t.why)
    out.append(
        CheckResult(
            f"{name}/pinocchio rnea(native aba(τ)) = τ",
            "property",
            err,
            bound,
            why,
            err <= bound,
            per,
        )
    )
    return out


#: Round-off of solving M x = b, relative: both sides' solves (backward stable, ~n ε ‖M‖ each)
#: and their right-hand sides (~n ε ‖b‖), each amplified by cond(M): 4 n ε cond(M).
SOLVE_ROUNDOFF = 4.0


def conditioned(bound: float, m: np.ndarray, why: str) -> tuple[float, str]:
    """The bound of a quantity that solves M x = b (aba, and the rnea∘aba round trip): the
    general bound, or SOLVE_ROUNDOFF · n · ε · max cond(M) over the samples when a badly
    conditioned M (a 36-joint human: 2.5e7) makes round-off larger. m: (samples, n, n)."""
    n = m.shape[-1]
    cond = float(np.max(np.linalg.cond(m)))
    solve = SOLVE_ROUNDOFF * n * np.finfo(float).eps * cond
    if solve <= bound:
        return bound, why
    return solve, (
        f"{why} Here cond(M) reaches {cond:.3g}: solving M x = b errs by up to "
        f"{SOLVE_ROUNDOFF:g} n ε cond(M) = {solve:.2g} (two backward-stable solves and their "
        "right-hand sides, each amplified by cond(M)), which is the bound."
    )


def check_table(checks, first: str = "check", value: str = "error", bound: str = "tolerance"):
    """A report table of checks, one row each (the name after its ``MODEL/`` prefix, the
    value, its bound, the verdict), coloured by pass or fail."""

    return Table(
        [first, value, bound, "verdict"],
        [[c.name.split("/", 1)[1], c.error, c.tolerance, c.passed] for c in checks],
        ["pass" if c.passed else "fail" for c in checks],
    )


def static_stage(run: ModelRun, model, opts: RunOptions, fig_dir: Path | None) -> None:
    """Static cross-check with Pinocchio, closed forms and properties."""

    skipped: list[str] = []
    checks = run_static_check(
        model, samples=opts.samples, seed=opts.seed, shipped=run.shipped, skipped=skipped
    )
    run.checks.extend(checks)
    blocks: list[object] = [
        Paragraph(
            f"{opts.samples} seeded random states (q, q̇, τ) (seed {opts.seed}); angles uniform in "
            "[−π, π], rates in [−2, 2] rad/s, efforts up to the model's gravity torque. Each error "
            "is the largest difference over the samples divided by the largest norm of Pinocchio's "
            "value. " + tolerance("static").why
        )
    ]
    if fig_dir is not None:
        fname = f"{slug(run.name)}_static_errors.png"
        static_error_figure(
            checks,
            fig_dir / fname,
            title=f"{run.name}: native vs Pinocchio over {opts.samples} states",
        )
        blocks.append(
            Figure(
                fname,
                "Error distributions of every static quantity against "
                "Pinocchio (log scale), with the tolerance.",
            )
        )
    blocks.append(check_table(checks, first="quantity"))
    blocks.append(
        Paragraph(
            "Not checks: M's symmetry (the builder forms the upper triangle and mirrors it, so "
            "it is symmetric by construction; both triangles are compared with Pinocchio's "
            "full crba above)"
            + (
                f"; {', '.join(skipped)}, which vanish identically because M does not depend "
                "on q for this model (a comparison of zero with zero)."
                if skipped
                else "."
            )
        )
    )
    if skipped:
        run.data["not_checked"] = skipped
    chain = model.chain
    if getattr(model, "floating", False):
        blocks.insert(
            1,
            Paragraph(
                f"A floating base: the root link '{chain.base_link}' on a free flyer, compared "
                "with Pinocchio's JointModelFreeFlyer: q = (position, quaternion x y z w, "
                f"joints), nq = {model.nq}; v = (linear and angular velocity in the root's "
                f"local axes, joint rates), nv = {model.nv}. The root's states are a random "
                "position within 1 m and a uniformly random orientation; C is Echeandia and "
                "Wensing's for quasi-velocities (bgcrane.rigid.floating); Ṁ − 2C is checked along "
                "the exponential map (FloatingModel.integrate), not along q + v dt."
            ),
        )
    if not chain.is_serial:
        branches = sum(1 for i in range(-1, chain.dof) if list(chain.parents).count(i) > 1)
        blocks.insert(
            1,
            Paragraph(
                f"A kinematic tree: {chain.dof} moving joints, {branches} branching bod"
                f"{'y' if branches == 1 else 'ies'}, joints in Pinocchio's depth-first order "
                "(its joint order is checked equal)."
            ),
        )
    mimics = [(j.name, *j.mimic) for j in chain.joints if j.mimic is not None]
    if mimics:
        text = "; ".join(f"'{n}' mimics '{of}' (× {k:g} + {c:g})" for n, of, k, c in mimics)
        blocks.insert(
            1,
            Paragraph(
                f"Mimic joints count as independent joints, as Pinocchio's URDF parser makes "
                f"them (its default, mimic=False): {text}. The coupling is not applied.",
                "warn",
            ),
        )
        run.data["mimic_joints"] = [
            {"joint": n, "mimics": of, "multiplier": k, "offset": c} for n, of, k, c in mimics
        ]
    run.sections.append(Section(f"{run.name}-static", f"{run.name}: static cross-check", blocks))
