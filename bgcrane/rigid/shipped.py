"""The shipped models by name: ``load("crane")`` and the files behind it.

The public names are re-exported by :mod:`bgcrane` (``bgcrane.load``, ``bgcrane.model_path``,
``bgcrane.SHIPPED_MODELS``, ``bgcrane.MODELS_DIR``); modules of bgcrane import them from here,
never from the package's root.
"""

from __future__ import annotations

from pathlib import Path

from bgcrane.errors import InputError
from bgcrane.paths import data_dir
from bgcrane.rigid.floating import FloatingModel, load_floating
from bgcrane.rigid.model import Model, load_model

__all__ = ["MODELS_DIR", "SHIPPED_MODELS", "load", "model_path"]

#: The shipped model files: ``models/`` at the top of the repository, ``bgcrane/data/`` of a
#: wheel (:func:`bgcrane.paths.data_dir`).
MODELS_DIR = data_dir()
#: Names accepted by :func:`load`, with their tip frames.
SHIPPED_MODELS = {"pendulum": "tip", "arm": "tip", "crane": "jib_tip"}


def model_path(name: str, kind: str = "urdf") -> Path:
    """Path of a shipped model file.

    Args:
        name: ``'pendulum'``, ``'arm'`` or ``'crane'``.
        kind: ``'urdf'`` or ``'mjcf'``.

    Returns:
        ``models/urdf/NAME.urdf`` or ``models/mjcf/NAME.xml``.

    Raises:
        InputError: unknown name or kind.
    """
    if name not in SHIPPED_MODELS:
        raise InputError("name", f"one of {sorted(SHIPPED_MODELS)} or a URDF path", repr(name))
    if kind == "urdf":
        return MODELS_DIR / "urdf" / f"{name}.urdf"
    if kind == "mjcf":
        return MODELS_DIR / "mjcf" / f"{name}.xml"
    raise InputError("kind", "'urdf' or 'mjcf'", repr(kind))


def load(
    name_or_path: str | Path, *, tip_frame: str | None = None, floating: bool = False
) -> Model | FloatingModel:
    """Load a shipped model by name, or any URDF kinematic tree by path.

    Args:
        name_or_path: ``'pendulum'``, ``'arm'``, ``'crane'``, or the path of a URDF file.
        tip_frame: the tip frame (default: the shipped model's, else the chain's leaf frame).
        floating: put the URDF's root link on a free-flyer joint (a legged robot, a
            humanoid): a :class:`bgcrane.rigid.floating.FloatingModel`, q = (position, quaternion
            x y z w, joints), v = (local linear and angular velocity, joint rates), as
            Pinocchio's ``JointModelFreeFlyer``.

    Returns:
        The native :class:`Model` (fixed base) or :class:`FloatingModel`.

    Raises:
        ModelFileError: the file is missing or bad.
        ModelStructureError: the file is not a kinematic tree (a loop, several roots, a
            floating or planar joint inside it).
    """
    key = str(name_or_path)
    if key in SHIPPED_MODELS:
        path, name, tip = model_path(key), key, tip_frame or SHIPPED_MODELS[key]
    else:
        path, name, tip = Path(name_or_path), None, tip_frame
    if floating:
        return load_floating(path, name=name, tip_frame=tip)
    return load_model(path, name=name, tip_frame=tip)
