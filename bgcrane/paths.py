"""Where bgcrane's shipped files are: the one function every module asks.

The files are edited in ``models/`` at the top of the repository (URDFs, MJCFs, the
equipment and hydraulics TOML, the seed's formula files, the vessel's RAO table). They are
the package ``bgcrane.data``: ``pyproject.toml`` maps that package onto ``models/``
(``[tool.setuptools] package-dir``), so that a wheel or an sdist carries them inside
``bgcrane/data/`` and an editable install finds them in ``models/`` itself, all through
:mod:`importlib.resources`.
"""

from __future__ import annotations

import os
from importlib.resources import files
from pathlib import Path

from bgcrane.errors import ModelFileError

__all__ = [
    "CACHE_ENV",
    "DATA_PACKAGE",
    "RUN_CACHE_ENV",
    "data_dir",
    "data_path",
    "kernel_cache_dir",
    "package_dir",
    "run_cache_dir",
]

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


def package_dir() -> Path:
    """The folder of the bgcrane package itself (its sources: what the run cache hashes)."""
    return Path(__file__).resolve().parent


def _cache_dir(env: str, name: str) -> Path | None:
    """``$env`` if set (empty, ``0`` or ``off``: None, the cache off), else
    ``$XDG_CACHE_HOME/bgcrane/<name>`` (``~/.cache/bgcrane/<name>``)."""
    value = os.environ.get(env)
    if value is not None:
        return None if value.strip().lower() in ("", "0", "off") else Path(value)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "bgcrane" / name


#: Environment variable with the folder of the compiled-kernel cache; empty, ``0`` or ``off``
#: turns the cache off. Unset: ``$XDG_CACHE_HOME/bgcrane/kernels`` (``~/.cache/...``).
CACHE_ENV = "BGCRANE_KERNEL_CACHE"


def kernel_cache_dir() -> Path | None:
    """The folder of the on-disk kernel cache, or None when it is turned off (:data:`CACHE_ENV`).

    Each generated module is written there once as ``kernel_<sha256>.py`` (the name is the
    hash of the content, so a kernel is never overwritten by another) and numba keeps its
    compiled code in the ``__pycache__`` beside it (``cache=True``): a later process loads
    the machine code instead of compiling (~1.4 s for the crane with its payload). Deleting
    the folder is always safe.
    """
    return _cache_dir(CACHE_ENV, "kernels")


#: Environment variable with the folder of the on-disk run cache; empty, ``0`` or ``off``
#: turns it off. Unset: ``$XDG_CACHE_HOME/bgcrane/runs`` (``~/.cache/...``).
RUN_CACHE_ENV = "BGCRANE_RUN_CACHE"


def run_cache_dir() -> Path | None:
    """The folder of the on-disk cache of long runs, or None when it is off
    (:data:`RUN_CACHE_ENV`). Deleting it is always safe."""
    return _cache_dir(RUN_CACHE_ENV, "runs")
