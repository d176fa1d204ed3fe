"""bgcrane: bond-graph / Lagrange models of a pendulum, a two-link arm and a knuckle-boom crane."""

from __future__ import annotations

from bgcrane.errors import (
    BgcraneError,
    CausalityError,
    EngineError,
    InputError,
    ModelFileError,
    ModelStructureError,
    NumericalError,
    ReportError,
)
from bgcrane.io.chain import Chain
from bgcrane.io.urdf import load_chain
from bgcrane.rigid.floating import FloatingModel
from bgcrane.rigid.model import STANDARD_GRAVITY_M_S2, Model, load_model
from bgcrane.rigid.root_motion import BaseState
from bgcrane.rigid.shipped import MODELS_DIR, SHIPPED_MODELS, load, model_path

__version__ = "0.1.0"

__all__ = [
    "MODELS_DIR",
    "SHIPPED_MODELS",
    "STANDARD_GRAVITY_M_S2",
    "BaseState",
    "BgcraneError",
    "CausalityError",
    "Chain",
    "EngineError",
    "FloatingModel",
    "InputError",
    "Model",
    "ModelFileError",
    "ModelStructureError",
    "NumericalError",
    "ReportError",
    "__version__",
    "load",
    "load_chain",
    "load_model",
    "model_path",
]
