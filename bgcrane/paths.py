"""Where bgcrane's shipped files are: the one function every module asks.

The files are edited in ``models/`` at the top of the repository (URDFs, MJCFs, the
equipment and hydraulics TOML, the seed's formula files, the vessel's RAO table). They are
the package ``bgcrane.data``: ``pyproject.toml`` maps that package onto ``models/``
(``[tool.setuptools] package-dir``), so that a wheel or an sdist carries them inside
``bgcrane/data/`` and an editable install finds them in ``models/`` itself, all through
:mod:`importlib.resources`.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from bgcrane.errors import ModelFileError

__all__ = ["DATA_PACKAGE", "data_dir", "data_path"]

#: The package that holds the shipped files (``models/`` in the repository).
DATA_PACKAGE = "bgcrane.data"


def data_dir() -> Path:
    """The folder of the shipped files: ``models/`` of an editable install or a checkout,
    ``bgcrane/data/`` of a wheel.

    Raises:
        ModelFileError: the installation has no data (a build that left it out), or keeps
            it where it is not a folder (a zipped install).
    """

    try:
        root = files(DATA_PACKAGE)
    except ModuleNotFoundError:
        # The repository on sys.path without an install (PYTHONPATH=.): models/ beside it.
        root = Path(__file__).resolve().parents[1] / "models"
    folder = Path(str(root))
    if not (folder / "urdf").is_dir():
        raise ModelFileError(
            folder,
            "the shipped model files (urdf/, mjcf/, ...) are not here: reinstall bgcrane "
            "from a wheel or a checkout that has them",
        )
    return folder


def data_path(*parts: str) -> Path:
    """A shipped file or folder, e.g. ``data_path("urdf", "crane.urdf")``."""
    return data_dir().joinpath(*parts)
