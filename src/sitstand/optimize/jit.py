"""Compile CasADi functions to C once and keep the shared library (a content-addressed cache).

CasADi's own JIT compiles on every build. Here the functions are code-generated into
one C file; its SHA-256 (with the compiler flags) names a shared library in the cache
directory (``$SITSTAND_CACHE`` or ``~/.cache/sitstand/jit``); the library is compiled
only if absent (written under a temporary name and renamed, so parallel builds do not
collide) and loaded with ``casadi.external``. A later build of the same structure
costs the code generation and a ``dlopen``: milliseconds.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

FLAGS = ("-O2", "-fPIC", "-shared")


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


def compile_functions(functions: list[ca.Function], stem: str = "sitstand") -> list[ca.Function]:
    """The same functions, compiled to C (through the cache); unchanged if no compiler.

    Returns:
        one ``casadi.external`` per input function, same names and signatures.
    """
    cc = compiler()
    if cc is None:
        return functions
    with tempfile.TemporaryDirectory() as tmp:
        gen = ca.CodeGenerator(f"{stem}.c", {"with_header": False})
        for f in functions:
            gen.add(f)
        gen.generate(tmp + os.sep)
        source = Path(tmp, f"{stem}.c").read_bytes()
    digest = hashlib.sha256(source + " ".join(FLAGS).encode()).hexdigest()[:24]
    directory = cache_dir()
    library = directory / f"{stem}_{digest}.so"
    if not library.exists():
        with tempfile.TemporaryDirectory(dir=directory) as tmp:
            c_file = Path(tmp, f"{stem}.c")
            c_file.write_bytes(source)
            out = Path(tmp, library.name)
            subprocess.run([cc, *FLAGS, str(c_file), "-o", str(out), "-lm"], check=True,
                           capture_output=True)
            os.replace(out, library)
    return [ca.external(f.name(), str(library)) for f in functions]
