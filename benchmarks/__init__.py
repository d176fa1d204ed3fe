"""Benchmarks of bgcrane against Pinocchio and MuJoCo (run: python -m benchmarks.run)."""
