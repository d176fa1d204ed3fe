"""validate: the harness that checks bgcrane against Pinocchio and MuJoCo and writes reports."""

__all__ = ["__version__"]

__version__ = "0.1.0"
