"""The C compiler of the compiled kernels, and their library cache.

:func:`c_compiler` finds the system's compiler (``$CC``, else ``cc``) and the fastest flags it
accepts (:data:`C_FLAGS`, :data:`C_NATIVE`, and libmvec's vector cos and sin when the CPU has
AVX2), once per process; :func:`build_c_library` compiles a generated source into a shared
library kept under the hash of the source, compiler, flags and CPU in the kernel cache
(:func:`bgcrane.paths.kernel_cache_dir`). Used by the rigid-body kernels, the loop
kernels and the stiff integrator alike.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
from pathlib import Path

from bgcrane.errors import InputError
from bgcrane.paths import kernel_cache_dir

__all__ = ["C_FLAGS", "C_NATIVE", "build_c_library", "c_compiler", "c_flags"]

_COMPILER: list = []
_SCRATCH: list = []  # the process's temporary library folder when the cache is off


#: The C backend's optimisation: ``-O1`` (as fast as ``-O2`` on the traced straight-line
#: code, measured, at half the compile time), IEEE arithmetic in the traced order
#: (``-ffp-contract=off``: no fused multiply-adds, so a lane equals scalar code bitwise).
C_FLAGS = ("-O1", "-ffp-contract=off", "-fPIC", "-shared")
#: Tried once per process: the vector instructions of this machine's CPU (AVX2 gives the
#: 4-double lanes one register); dropped when the compiler refuses it.
C_NATIVE = "-march=native"


def c_compiler() -> str | None:
    """The C compiler the ``c`` backend uses (``$CC``, else ``cc``), or None when it does
    not compile a one-line library (checked once per process)."""
    return _compiler()[0]


def c_flags() -> tuple[str, ...]:
    """The flags the ``c`` backend compiles with: :data:`C_FLAGS`, :data:`C_NATIVE` when the
    compiler accepts it, and ``-DBG_MVEC`` (cos and sin from glibc's vector math library,
    linked with ``-lmvec``) when the CPU has AVX2 and the library links; empty when there is
    no compiler."""
    return _compiler()[1]


def _compiler() -> tuple[str | None, tuple[str, ...]]:
    if _COMPILER:
        return _COMPILER[0]

    cc = os.environ.get("CC") or "cc"
    found: tuple[str | None, tuple[str, ...]] = (None, ())
    probe = "double probe(double x) { return x + 1.0; }\n"
    probe_mvec = (
        "typedef double v4 __attribute__((vector_size(32)));\nv4 _ZGVdN4v_sin(v4);\n"
        "v4 probe(v4 x) { return _ZGVdN4v_sin(x); }\n"
    )
    candidates = [(C_FLAGS, probe, ()), ((*C_FLAGS, C_NATIVE), probe, ())]
    if _avx2():
        candidates.append(((*C_FLAGS, C_NATIVE, "-DBG_MVEC"), probe_mvec, ("-lmvec",)))
    if shutil.which(cc):
        with tempfile.TemporaryDirectory() as tmp:
            src = os.path.join(tmp, "probe.c")
            for flags, text, libs in reversed(candidates):  # the fastest that works
                with open(src, "w") as f:
                    f.write(text)
                try:
                    done = subprocess.run(
                        [cc, *flags, "-o", os.path.join(tmp, "p.so"), src, *libs],
                        capture_output=True,
                        timeout=60,
                    )
                except (OSError, subprocess.TimeoutExpired):
                    break
                if done.returncode == 0:
                    found = (cc, tuple(flags))
                    break
    _COMPILER.append(found)
    return found


def _avx2() -> bool:
    """Whether this CPU has AVX2 (Linux ``/proc/cpuinfo``; False elsewhere)."""
    return " avx2" in _cpu_identity()


def _cpu_identity() -> str:
    """What ``-march=native`` compiles for: the CPU's model and feature flags (Linux
    ``/proc/cpuinfo``, else :func:`platform.processor`), so that a kernel cache shared by
    machines of different CPUs never hands one a library with instructions it lacks."""

    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            keep = [ln for ln in f if ln.startswith(("model name", "flags", "Features"))]
        return "".join(sorted(set(keep)))
    except OSError:
        return f"{platform.machine()} {platform.processor()}"


def build_c_library(source: str):
    """Compile ``source`` into a shared library, kept in the kernel cache under the hash of
    the source, the compiler and its flags (with ``-march=native``: and the CPU), and return
    its path; a cached library is reused.

    Raises:
        InputError: no working C compiler, or the compiler rejects the source.
    """

    cc, flags = _compiler()
    if cc is None:
        raise InputError("backend", "'c' with a C compiler ($CC or cc)", "none works")
    cpu = _cpu_identity() if C_NATIVE in flags else ""
    digest = hashlib.sha256("\0".join([cc, *flags, cpu, source]).encode()).hexdigest()[:32]
    folder = kernel_cache_dir()
    if folder is None:  # cache off: one temporary folder for this process
        if not _SCRATCH:
            _SCRATCH.append(tempfile.TemporaryDirectory(prefix="bgcrane-kernels-"))
        folder = Path(_SCRATCH[0].name)
    lib = Path(folder) / f"kernel_{digest}.so"
    if lib.is_file():
        return lib
    Path(folder).mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        src = Path(tmp) / "kernel.c"
        src.write_text(source, encoding="utf-8")
        out = Path(tmp) / "kernel.so"
        libs = ["-lmvec", "-lm"] if "-DBG_MVEC" in flags else ["-lm"]
        done = subprocess.run([cc, *flags, "-o", str(out), str(src), *libs], capture_output=True)
        if done.returncode != 0:
            raise InputError("C kernel", "source the compiler accepts", done.stderr[-500:])
        os.replace(out, lib)  # whole or not at all: a concurrent process never sees half
    return lib
