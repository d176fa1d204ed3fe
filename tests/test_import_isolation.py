"""bgcrane, the model under test, needs neither Pinocchio nor MuJoCo nor the harness."""

from __future__ import annotations

import subprocess
import sys
import textwrap


def test_bgcrane_imports_and_computes_without_engines():
    """With pinocchio, mujoco and validate blocked, every bgcrane module imports and works."""
    code = textwrap.dedent("""
        import importlib, pkgutil, sys

        class Block:
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in ("pinocchio", "mujoco", "validate"):
                    raise ImportError("blocked: " + name)
                return None

        sys.meta_path.insert(0, Block())
        import bgcrane
        for info in pkgutil.walk_packages(bgcrane.__path__, "bgcrane."):
            importlib.import_module(info.name)
        m = bgcrane.load("crane")
        print(m.mass_matrix([0.1, 0.2, 0.3]).shape)
        bad = [k for k in sys.modules if k.split(".")[0] in ("pinocchio", "mujoco", "validate")]
        print("engines:", bad)
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "(3, 3)" in out.stdout
    assert "engines: []" in out.stdout
