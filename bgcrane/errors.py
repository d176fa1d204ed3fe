"""The exception hierarchy of bgcrane and of the validation harness built on it."""

from __future__ import annotations

__all__ = [
    "BgcraneError",
    "CausalityError",
    "EngineError",
    "InputError",
    "ModelFileError",
    "ModelStructureError",
    "NumericalError",
    "ReportError",
]


class BgcraneError(Exception):
    """Base of every error that bgcrane and validate raise on purpose.

    Catch this to tell a user's mistake (bad file, bad argument, diverging rollout) from a bug.
    """


class InputError(BgcraneError, ValueError):
    """An argument has the wrong shape, type or value.

    Attributes:
        argument: name of the offending argument.
        expected: what was expected, in words.
        actual: what was given.
    """

    def __init__(self, argument: str, expected: str, actual: object):
        self.argument = argument
        self.expected = expected
        self.actual = actual
        super().__init__(f"{argument}: expected {expected}, got {actual}")


class ModelFileError(BgcraneError):
    """A model file (URDF, MJCF, equipment TOML) cannot be read or holds a bad value.

    Attributes:
        path: the file.
        element: the element or key at fault (e.g. ``link 'boom' / inertial / mass``), or None.
        value: the offending value, or None.
    """

    def __init__(
        self, path: object, message: str, *, element: str | None = None, value: object = None
    ):
        self.path = str(path)
        self.element = element
        self.value = value
        where = f"{self.path}"
        if element:
            where += f": {element}"
        text = f"{where}: {message}"
        if value is not None:
            text += f" (got {value!r})"
        super().__init__(text)


class ModelStructureError(ModelFileError):
    """A model's kinematic structure is not a supported serial chain (branch, loop, floating)."""


class NumericalError(BgcraneError):
    """A computation went numerically wrong: NaN/Inf, a singular mass matrix, a diverging rollout.

    Attributes:
        time_s: the simulated time [s] at which it was detected, or None.
        state: the state at that time, or None.
    """

    def __init__(self, message: str, *, time_s: float | None = None, state: object = None):
        self.time_s = time_s
        self.state = state
        text = message
        if time_s is not None:
            text += f" at t = {time_s:.6g} s"
        if state is not None:
            text += f", state = {state}"
        super().__init__(text)


class EngineError(BgcraneError):
    """A reference engine (Pinocchio, MuJoCo) refused a model or failed; wraps its message.

    Attributes:
        engine: ``'pinocchio'`` or ``'mujoco'``.
        path: the model file, or None.
    """

    def __init__(self, engine: str, message: str, *, path: object = None):
        self.engine = engine
        self.path = None if path is None else str(path)
        where = f"{self.path}: " if self.path else ""
        super().__init__(f"{where}{engine}: {message}")


class CausalityError(BgcraneError):
    """A bond graph cannot be given a causality that yields explicit state equations."""


class DifferentialIndexError(CausalityError):
    """A bond graph's derivative causality needs more than one time derivative of what the
    states give (its differential index is above one): e.g. a storage element in derivative
    causality whose input is made of another one's output, or of an input signal (held per
    step, so without a derivative). The message names the elements and the path."""


class ReportError(BgcraneError):
    """A report cannot be written (destination exists, not writable, ...)."""
