"""Real robot descriptions (tests/data/robots, from example-robot-data): serial arms and
kinematic trees (grippers, quadrupeds with their base fixed, two-armed robots, a humanoid)
through every static check against Pinocchio.

Measured on these files (200 states, seed 0): every quantity within 1.1e-13 of Pinocchio's,
relative (kinova's aba, cond(M) up to 1.9e4; talos_reduced, 32 joints: 6.1e-14); the checks'
own bound is the general 1e-10 (validate/results/tolerances.py, "static"), which holds for cond(M)
up to ~1e5.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import bgcrane
from validate.engines.pinocchio_backend import PinocchioModel
from validate.stages.static_check import run_static_check

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

ROBOTS = Path(__file__).parent / "data" / "robots"
#: (file, moving joints, is a tree)
CORPUS = [
    ("panda.urdf", 9, True),
    ("solo12.urdf", 12, True),
    ("baxter.urdf", 19, True),
    ("talos_reduced.urdf", 32, True),
    ("a1.urdf", 12, True),
    ("ur5_robot.urdf", 6, False),
    ("kinova.urdf", 6, False),
    ("double_pendulum.urdf", 2, False),
    ("z1.urdf", 7, False),
    ("so100.urdf", 6, False),
    ("TwoDofs.urdf", 2, False),
    ("finger_edu.urdf", 3, False),
]


@pytest.mark.parametrize(("name", "dof", "tree"), CORPUS, ids=[c[0] for c in CORPUS])
def test_every_static_check_holds_on_a_real_robot(name, dof, tree):
    model = bgcrane.load(ROBOTS / name)
    assert model.dof == dof and model.chain.is_serial is not tree
    # Pinocchio numbers the joints the same way (PinocchioModel refuses another order).
    ref = PinocchioModel(model.urdf_path, model.joint_names)
    checks = run_static_check(model, samples=60, seed=0, reference=ref)
    failed = [(c.name, c.error, c.tolerance) for c in checks if not c.passed]
    assert not failed, failed
    vs_pinocchio = [c for c in checks if c.name.endswith("vs pinocchio")]
    assert len(vs_pinocchio) >= 9


def test_a_tree_has_no_inertia_between_its_branches():
    """Panda's two fingers move relative to the hand: M couples each finger to the arm's
    joints and not to the other finger (written out, not taken from the builder)."""
    model = bgcrane.load(ROBOTS / "panda.urdf")
    names = model.joint_names
    f1, f2 = names.index("panda_finger_joint1"), names.index("panda_finger_joint2")
    q = np.random.default_rng(1).uniform(-1, 1, (5, model.dof))
    m = model.mass_matrix(q)
    assert np.all(m[:, f1, f2] == 0.0) and np.all(m[:, f2, f1] == 0.0)
    assert np.all(np.abs(m[:, 0, f1]) > 0.0)  # the base joint carries the finger
    assert model.chain.joints[f2].mimic == ("panda_finger_joint1", 1.0, 0.0)


def test_validate_says_mimic_joints_are_independent(tmp_path):
    import json

    from validate.cli import main

    out = tmp_path / "r.json"
    code = main(["--urdf", str(ROBOTS / "panda.urdf"), "--no-report", "--no-audit",
                 "--quiet", "--samples", "30", "--json", str(out)])  # fmt: skip
    assert code == 0
    (run,) = json.loads(out.read_text())["models"]
    assert run["mimic_joints"] == [
        {"joint": "panda_finger_joint2", "mimics": "panda_finger_joint1", "multiplier": 1.0,
         "offset": 0.0}
    ]  # fmt: skip
