"""Random serial chains (1 to 7 DOF, every joint type, fixed links, full inertias) vs Pinocchio."""

from __future__ import annotations

import numpy as np
import pytest

import bgcrane
from validate.engines.pinocchio_backend import PinocchioModel
from validate.stages.static_check import relative_errors, run_static_check

from .chains import random_chain_urdf

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

#: 5 chains of each size 1..7 (35 chains), 60 states each: every quantity on every chain.
CHAINS = [(dof, seed) for dof in range(1, 8) for seed in range(5)]


@pytest.fixture(scope="module")
def chain_results(tmp_path_factory):
    """Static cross-check results of every random chain, computed once."""
    out = {}
    folder = tmp_path_factory.mktemp("chains")
    for dof, seed in CHAINS:
        rng = np.random.default_rng(1000 * dof + seed)
        text, tip = random_chain_urdf(rng, dof)
        path = folder / f"chain_{dof}_{seed}.urdf"
        path.write_text(text)
        model = bgcrane.load(path, tip_frame=tip)
        ref = PinocchioModel(path, model.joint_names)
        out[(dof, seed)] = (
            model,
            ref,
            run_static_check(model, samples=60, seed=seed, reference=ref),
        )
    return out


#: The checks a chain whose M depends on q must get: each quantity against Pinocchio and the
#: three properties (so that an empty or short result cannot pass).
EXPECTED = (
    "M (crba) vs", "C (computeCoriolisMatrix) vs", "C q̇ vs", "g (computeGeneralizedGravity) vs",
    "C q̇ + g (nonLinearEffects) vs", "q̈ (aba) vs", "τ (rnea) vs", "kinetic energy vs",
    "potential energy vs", "tip Jacobian", "M positive definite", "Ṁ − 2C skew-symmetric",
    "pinocchio rnea(native aba(τ)) = τ",
)  # fmt: skip


#: The checks of C, which a model whose M does not depend on q leaves out.
C_CHECKS = ("C (computeCoriolisMatrix) vs", "C q̇ vs", "Ṁ − 2C skew-symmetric")


def _assert_every_check_made(results, model, ref) -> None:
    """Each expected check made once. Whether C's are expected is decided by the reference
    engine, not by the output under test: Pinocchio's C at random states is zero exactly
    when M is constant (a star of prismatic or base-mounted joints)."""
    rng = np.random.default_rng(3)
    q = rng.uniform(-np.pi, np.pi, (8, model.dof))
    v = rng.standard_normal((8, model.dof))
    c_ref = np.asarray(ref.coriolis_matrix(q, v))
    scale = float(np.max(np.abs(np.asarray(ref.mass_matrix(q)))))
    c_vanishes = float(np.max(np.abs(c_ref))) <= 1e-12 * scale
    expected = [e for e in EXPECTED if not (c_vanishes and e in C_CHECKS)]
    names = [r.name.split("/", 1)[1] for r in results]
    missing = [e for e in expected if sum(n.startswith(e) for n in names) != 1]
    assert not missing and len(names) == len(expected), (missing, names, c_vanishes)
    assert all(len(r.samples) > 0 for r in results if r.samples is not None)


@pytest.mark.parametrize(("dof", "seed"), CHAINS, ids=[f"dof{d}-seed{s}" for d, s in CHAINS])
def test_random_chain_matches_pinocchio(chain_results, dof, seed):
    """Every static quantity and property of a random chain agrees with Pinocchio / holds.

    Tolerance 1e-10 relative (validate.results.tolerances 'static'); the random chains have M with
    condition numbers up to ~1e5, so aba keeps ~1e-11 accuracy.
    """
    model, ref, results = chain_results[(dof, seed)]
    assert model.dof == dof
    _assert_every_check_made(results, model, ref)
    bad = [f"{r.name}: {r.error:.2e} > {r.tolerance:.0e}" for r in results if not r.passed]
    assert not bad, bad


def test_random_chains_cover_every_joint_type_and_fixed_links(chain_results):
    """The generator really produces the cases it claims: all joint types and merged links."""
    types = set()
    merged = 0
    for model, _, _ in chain_results.values():
        types |= {j.type for j in model.chain.joints}
        merged += sum(len(b.links) > 1 for b in model.chain.bodies)
    assert types == {"revolute", "continuous", "prismatic"}
    assert merged > 10


def test_continuous_joint_configuration_is_converted(chain_results):
    """Pinocchio's (cos, sin) configuration of continuous joints is built from the angle."""
    for model, ref, _ in chain_results.values():
        if any(j.type == "continuous" for j in model.chain.joints):
            q = np.linspace(-3.0, 3.0, model.dof)
            assert ref.model.nq > ref.model.nv
            err, _ = relative_errors(model.mass_matrix(q)[None], ref.mass_matrix(q)[None])
            assert err < 1e-10
            return
    pytest.fail("no chain with a continuous joint")


#: Random trees: 4 of each size 3..9, branching at random bodies, also through fixed links.
TREES = [(dof, seed) for dof in range(3, 10) for seed in range(4)]


@pytest.mark.parametrize(("dof", "seed"), TREES, ids=[f"tree{d}-seed{s}" for d, s in TREES])
def test_random_tree_matches_pinocchio(tmp_path, dof, seed):
    """The same checks on random kinematic trees (Pinocchio's joint order checked equal)."""
    rng = np.random.default_rng(7000 + 100 * dof + seed)
    text, tip = random_chain_urdf(rng, dof, tree=True)
    path = tmp_path / "tree.urdf"
    path.write_text(text)
    model = bgcrane.load(path, tip_frame=tip)
    ref = PinocchioModel(path, model.joint_names)
    results = run_static_check(model, samples=40, seed=seed, reference=ref)
    _assert_every_check_made(results, model, ref)
    bad = [f"{r.name}: {r.error:.2e} > {r.tolerance:.0e}" for r in results if not r.passed]
    assert not bad, bad


def test_random_trees_branch():
    """The generator's trees do branch (most of them), so the test above tests trees."""
    branched = 0
    for dof, seed in TREES:
        rng = np.random.default_rng(7000 + 100 * dof + seed)
        text, _ = random_chain_urdf(rng, dof, tree=True)
        import tempfile
        from pathlib import Path

        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "t.urdf"
            path.write_text(text)
            branched += not bgcrane.load(path).chain.is_serial
    assert branched >= 0.8 * len(TREES)
