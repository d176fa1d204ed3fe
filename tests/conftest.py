"""Session fixtures: each model and its Pinocchio reference, computed once."""

from __future__ import annotations

import numpy as np
import pytest

import bgcrane

SHIPPED = ("pendulum", "arm", "crane")
#: Samples of the static cross-check, as the core issue asks (at least 1000).
STATIC_SAMPLES = 1000


@pytest.fixture(scope="session", params=SHIPPED)
def model_name(request) -> str:
    """Each shipped model's name."""
    return request.param


@pytest.fixture(scope="session")
def native_models() -> dict[str, bgcrane.Model]:
    """The shipped models, loaded once."""
    return {name: bgcrane.load(name) for name in SHIPPED}


@pytest.fixture(scope="session")
def static_results(native_models):
    """The static cross-check of every shipped model against Pinocchio, seed 0."""
    from validate.static_check import run_static_check

    return {
        name: run_static_check(m, samples=STATIC_SAMPLES, seed=0)
        for name, m in native_models.items()
    }


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator, fresh for each test."""
    return np.random.default_rng(12345)
