"""numba compilation of the generated kernel modules.

:func:`resolve_backend` picks ``"numba"`` or a fallback, :func:`import_numba` imports numba with
a one-line error when it is missing, and :func:`compile_module` gives the one
:class:`CompiledModule` per source in this process: its loops compiled on first use, from a copy
of the source written to the kernel cache (:func:`bgcrane.paths.kernel_cache_dir`) so that
numba's own on-disk cache can find them. The job is the compilation only: the source is
:mod:`bgcrane.numerics.emit`'s.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import tempfile
import threading
import time

import numpy as np

from bgcrane.errors import InputError
from bgcrane.numerics.emit import SIGNATURES
from bgcrane.paths import kernel_cache_dir

__all__ = ["CompiledModule", "compile_module", "import_numba", "resolve_backend"]


def resolve_backend(backend: str, choices, fallback: str) -> str:
    """The backend to use: ``backend`` if it is one of ``choices``; ``"auto"`` becomes
    ``"numba"`` when numba imports, else ``fallback``.

    Raises:
        InputError: an unknown backend, or ``"numba"`` without numba installed.
    """
    if backend not in choices:
        raise InputError("backend", f"one of {tuple(choices)}", repr(backend))
    if backend == "auto":
        try:
            import_numba()
        except InputError:
            return fallback
        return "numba"
    if backend == "numba":
        import_numba()
    return backend


def import_numba():
    """The numba module.

    Raises:
        InputError: numba is not installed (or does not import).
    """
    try:
        import numba
    except ImportError as exc:
        raise InputError(
            "backend",
            "'numba' with numba installed: pip install numba, or the jit extra "
            "(pip install -e '.[jit]')",
            f"numba not importable ({exc})",
        ) from None
    return numba


def _cached_namespace(source: str, digest: str) -> dict[str, object] | None:
    """The generated module imported from its file in the cache (written if missing), or None
    if the cache is off or cannot be written (the caller then compiles in memory)."""
    folder = kernel_cache_dir()
    if folder is None:
        return None
    text = "import numpy as np\n\n" + source
    path = folder / f"kernel_{hashlib.sha256(text.encode()).hexdigest()[:32]}.py"
    try:
        if not (path.is_file() and path.read_text(encoding="utf-8") == text):
            folder.mkdir(parents=True, exist_ok=True)
            # Written whole or not at all: a process that reads it never sees half a file.
            fd, tmp = tempfile.mkstemp(dir=folder, prefix=".kernel-", suffix=".tmp")
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(text)
            os.replace(tmp, path)
        name = f"bgcrane_kernel_{digest}"
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)  # type: ignore[union-attr]
    except OSError:
        return None
    sys.modules.setdefault(name, module)  # numba's cache finds functions by their module
    return module.__dict__


class CompiledModule:
    """A :func:`rk4_module_source` module whose loops numba compiles on first use.

    Each loop is compiled eagerly for its signature in :data:`SIGNATURES` the first time
    :meth:`function` asks for it, with IEEE semantics (``fastmath`` off; numpy's error model,
    so x / 0 gives inf or NaN as numpy does) and ``nogil``, so that threads run it on separate
    parts of a batch in parallel.

    Attributes:
        source: the module's source.
        seconds: total compile time so far [s] (with a warm on-disk cache: the time to load
            the cached machine code).
        cached: numba's on-disk cache is used (:func:`bgcrane.paths.kernel_cache_dir`).
    """

    def __init__(self, source: str, *, signatures=None, helpers=("_maximum", "rhs")):
        numba = import_numba()
        self.source = source
        self._signatures = SIGNATURES if signatures is None else dict(signatures)
        self.seconds = 0.0
        self._numba = numba
        self._lock = threading.Lock()
        self._funcs: dict[str, object] = {}
        digest = hashlib.sha256(source.encode()).hexdigest()[:16]
        namespace = _cached_namespace(source, digest)
        self.cached = namespace is not None
        if namespace is None:
            namespace = {"np": np}
            exec(compile(source, f"<bgcrane kernel {digest}>", "exec"), namespace)
        self._opts = {
            "nogil": True,
            "error_model": "numpy",
            "fastmath": False,
            "cache": self.cached,
        }
        # Called, not inlined by numba (LLVM still inlines them): inlining in numba's IR
        # doubled the compile time and ran slower.
        for name in helpers:
            if name in namespace:
                namespace[name] = numba.njit(**self._opts)(namespace[name])
        self._namespace = namespace

    def function(self, name: str) -> tuple[object, float]:
        """The compiled loop ``name`` (a key of :data:`SIGNATURES`), and the seconds this call
        spent compiling it (0 if it was compiled before)."""
        with self._lock:
            fn = self._funcs.get(name)
            if fn is not None:
                return fn, 0.0
            start = time.perf_counter()
            fn = self._numba.njit(self._signatures[name], **self._opts)(self._namespace[name])
            seconds = time.perf_counter() - start
            self.seconds += seconds
            self._funcs[name] = fn
            return fn, seconds


#: Compiled modules by source, so that one process compiles each kernel once.
_MODULES: dict[str, CompiledModule] = {}
_MODULES_LOCK = threading.Lock()


def compile_module(source: str, *, signatures=None, helpers=("_maximum", "rhs")) -> CompiledModule:
    """The :class:`CompiledModule` of ``source``, one per source in this process.

    Args:
        source: the module's source.
        signatures: numba signatures of its loops by name (default :data:`SIGNATURES`, those
            of :func:`rk4_module_source`).
        helpers: the module's functions the loops call, compiled lazily (those missing from
            the source are skipped).

    Raises:
        InputError: numba is not installed.
    """
    with _MODULES_LOCK:
        module = _MODULES.get(source)
        if module is None:
            module = _MODULES[source] = CompiledModule(
                source, signatures=signatures, helpers=helpers
            )
        return module
