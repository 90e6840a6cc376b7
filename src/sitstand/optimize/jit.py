"""Compile CasADi functions to C once and keep the shared libraries (a content-addressed cache).

CasADi's own JIT compiles on every build. Here each function is code-generated into its
own C file; the file's SHA-256 (with the compiler flags) names a shared library in the
cache directory (``$SITSTAND_CACHE`` or ``~/.cache/sitstand/jit``). Missing libraries are
compiled concurrently (one compiler process per function, so the largest function sets
the wall time), each written under a temporary name and renamed, so parallel builds do
not collide; then they are loaded with ``casadi.external``. A later build of the same
structure costs the code generation and a ``dlopen``: milliseconds.

Flags: ``-Og`` compiled the unaided problem's functions in 0.3 s against 0.7 s for
``-O1`` and 0.9 s for ``-O2``, and the solves were as fast (measured side by side);
``-O0`` solved 1.5 times slower. ``$SITSTAND_CFLAGS`` replaces the optimisation flags.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca

FLAGS = ("-Og",)
REQUIRED = ("-fPIC", "-shared", "-w")


def flags() -> tuple[str, ...]:
    """Compiler flags: :data:`FLAGS` (or ``$SITSTAND_CFLAGS``) and -fPIC -shared -w."""
    custom = os.environ.get("SITSTAND_CFLAGS")
    return (*(custom.split() if custom else FLAGS), *REQUIRED)


def cache_dir() -> Path:
    root = os.environ.get("SITSTAND_CACHE")
    path = Path(root) if root else Path.home() / ".cache" / "sitstand" / "jit"
    path.mkdir(parents=True, exist_ok=True)
    return path


def compiler() -> str | None:
    """The C compiler to use (``$CC``, gcc or cc), or None."""
    for name in (os.environ.get("CC"), "gcc", "cc"):
        if name and shutil.which(name):
            return name
    return None


def _source(function: ca.Function, tmp: str) -> bytes:
    gen = ca.CodeGenerator(f"{function.name()}.c", {"with_header": False})
    gen.add(function)
    gen.generate(tmp + os.sep)
    return Path(tmp, f"{function.name()}.c").read_bytes()


def compile_functions(functions: list[ca.Function], stem: str = "sitstand") -> list[ca.Function]:
    """The same functions, compiled to C (through the cache); unchanged if no compiler.

    Returns:
        one ``casadi.external`` per input function, same names and signatures.
    """
    cc = compiler()
    if cc is None:
        return functions
    try:
        return _compile(functions, stem, cc)
    except (OSError, RuntimeError) as error:  # no writable cache, a compiler failure
        warnings.warn(f"JIT compilation skipped ({error}); using CasADi's virtual machine",
                      RuntimeWarning, stacklevel=2)
        return functions


def _compile(functions: list[ca.Function], stem: str, cc: str) -> list[ca.Function]:
    used = flags()
    directory = cache_dir()
    libraries: list[Path] = []
    jobs: list[tuple[subprocess.Popen[bytes], Path, Path]] = []
    with tempfile.TemporaryDirectory(dir=directory) as tmp:
        for f in functions:
            source = _source(f, tmp)
            digest = hashlib.sha256(source + " ".join(used).encode()).hexdigest()[:24]
            library = directory / f"{stem}_{f.name()}_{digest}.so"
            libraries.append(library)
            if library.exists():
                continue
            c_file = Path(tmp, f"{f.name()}.c")
            out = Path(tmp, library.name)
            process = subprocess.Popen([cc, *used, str(c_file), "-o", str(out), "-lm"],
                                       stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
            jobs.append((process, out, library))
        for process, out, library in jobs:
            _, err = process.communicate()
            if process.returncode != 0:
                raise RuntimeError(f"C compilation failed: {err.decode()[:500]}")
            os.replace(out, library)
    return [ca.external(f.name(), str(lib)) for f, lib in zip(functions, libraries)]
