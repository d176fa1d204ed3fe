"""bgcrane.rigid.loop_kernels: the loop terms compiled to C against the same source on Python floats
(the reference path a machine without a C compiler runs), through LoopModel's public API."""

from __future__ import annotations

import numpy as np
import pytest

from bgcrane.numerics.compiler import c_compiler
from bgcrane.rigid.loops import LoopModel
from tests.loop_models import four_bar_xml

pytestmark = pytest.mark.skipif(c_compiler() is None, reason="no C compiler")

#: Compiled and reference paths run the same operations (IEEE doubles, no fused multiply-adds,
#: libm's cos, sin, sqrt in both); the reference's zeros of a column of G stay exact zeros
#: through M⁻¹ where the trace's are structural, which may move a last bit. Measured (these
#: states, relative to each quantity's largest entry or 1): 1.2e-16 on the four-bar, 5.4e-18
#: on Andrews, 0 on the weld and the crane. The bound is ~1000 times the largest.
RELATIVE = 1e-13


def _models(tmp_path):
    path, weld = tmp_path / "four_bar.xml", tmp_path / "weld.xml"
    path.write_text(four_bar_xml(), encoding="utf-8")
    weld.write_text(four_bar_xml(weld=True), encoding="utf-8")
    return {
        "four_bar": path,
        "four_bar_weld": weld,
        "andrews": "models/benchmarks/andrews_squeezer.xml",
        "crane_cylinders": "models/mjcf/crane_cylinders.xml",
    }


@pytest.mark.parametrize("name", ["four_bar", "four_bar_weld", "andrews", "crane_cylinders"])
def test_the_compiled_terms_equal_the_reference_path(tmp_path, name):
    """Φ, G, γ, springs, energy and the dynamics (with and without Baumgarte) at random
    consistent states: the weld's frame closure, Andrews' spring, the crane's redundant
    rows (its KKT by the SVD on the kernel's M, f, γ)."""
    path = _models(tmp_path)[name]
    fast, ref = LoopModel.from_mjcf(path), LoopModel.from_mjcf(path)
    ref._kern = False  # the reference path: the same source on Python floats
    rng = np.random.default_rng(39)
    qs, vs = fast.random_consistent_states(rng, 4)
    tau = rng.uniform(-1.0, 1.0, (4, fast.n))
    assert fast._kernels() is not None and ref._kernels() is None
    for q, v, t in zip(qs, vs, tau, strict=True):
        pairs = [
            (fast.residual(q), ref.residual(q)),
            (fast.jacobian(q), ref.jacobian(q)),
            (fast.gamma(q, v), ref.gamma(q, v)),
            (fast.spring_force(q, v), ref.spring_force(q, v)),
            (np.array(fast.energy(q, v)), np.array(ref.energy(q, v))),
        ]
        for baum in (None, (10.0, 10.0)):
            a, b = fast.dynamics(q, v, t, baumgarte=baum), ref.dynamics(q, v, t, baumgarte=baum)
            assert a.rank == b.rank
            pairs += [(a.qdd, b.qdd), (a.lam, b.lam), (a.generalized_force, b.generalized_force)]
        for x, y in pairs:
            scale = max(1.0, float(np.max(np.abs(y), initial=0.0)))
            assert np.max(np.abs(x - y), initial=0.0) <= RELATIVE * scale
