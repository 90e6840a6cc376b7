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

Tiers: gcc's register allocation grows faster than linearly with the size of one
straight-line function, and the six-bar's span Hessian is ~1 MB of C: 11.7 s at ``-Og``
against 1.5 s at ``-O0`` (it then evaluates in 400 µs against 183 µs per span). A source
above :data:`TIERED_BYTES` whose optimised library (:data:`OPTIMISED_FLAGS`) is not yet
cached is therefore compiled at ``-O0`` (used at once), and the optimised library is
compiled by a low-priority background process into the cache, where the next build
finds it. The tiers compute the same operations in the same order (no fast-math, no
fused multiply-adds), so the numbers are the same; only the speed differs.
``$SITSTAND_CFLAGS`` (one set of flags for all) switches tiers off.

A quick compiler, when installed, replaces both on a first build: the Tiny C Compiler
(``tcc``, :data:`QUICK_COMPILER`) compiles the six-bar's 1.2 MB span Hessian in 0.04 s
(gcc: 1.4 s at ``-O0``, 12 s at ``-Og``), and its code runs about as fast as gcc's
``-O0``. Every function whose optimised library (``-Og`` below :data:`TIERED_BYTES`, the
background tier above) is not cached and whose source is larger than
:data:`QUICK_ABOVE_BYTES` is then compiled by it at once, and gcc makes the optimised
library in the background as above. It too computes the same operations in
the same order: the same numbers bit for bit (tested). ``$SITSTAND_QUICK_CC`` names
another quick compiler, or (empty) none; ``make demo``, ``make test`` and ``make bench``
install ``tcc`` where they can.

Without a quick compiler, a function may also be *interpreted* on a first build: the
caller gives, per function, a source size above which compiling it costs more than it
saves (``interpret_above``, from how often the function is called). Such a function is
used as it is, in CasADi's virtual machine (the same operations in the same order: the
same numbers bit for bit, measured on the five-link and six-bar problems' Jacobians and
Hessians, and tested), until its optimised library is in the cache; the background
compiler makes it as above. The NLP's thresholds and their measurements:
``INTERPRET_JACOBIAN_BYTES`` and ``INTERPRET_HESSIAN_BYTES`` in
:mod:`sitstand.optimize.nlp`. A build that used the quick tier, ``-O0`` or the virtual
machine is rebuilt by its owner once the optimised libraries exist
(:func:`compile_tracked`, ``CompiledProblem.upgradable``), so a long session (a sweep's
worker, the designer) does not keep the slow tier.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shlex
import shutil
import subprocess
import tempfile
import time
import warnings
from pathlib import Path

import casadi as ca

FLAGS = ("-Og",)
FAST_FLAGS = ("-O0",)
OPTIMISED_FLAGS = ("-O2", "-march=native", "-ffp-contract=off")
"""The background tier: this CPU's instruction set (the six-bar's span Hessian evaluates
in 130 µs against 172 µs at -Og); no contraction to fused multiply-adds, so the numbers
stay those of the other tiers. The library's name includes the CPU (see :func:`_cpu`)."""
REQUIRED = ("-fPIC", "-shared", "-w")
TIERED_BYTES = 400_000
"""C sources larger than this are compiled at :data:`FAST_FLAGS` first (see above)."""
QUICK_COMPILER = "tcc"
"""The first tier's compiler when it is installed (``$SITSTAND_QUICK_CC`` replaces it;
empty: none): see the module docstring."""
QUICK_ABOVE_BYTES = 100_000
"""Sources larger than this go to the quick compiler on a first build; smaller ones are
compiled by gcc at once, as without it (0.1–0.35 s each, side by side, and their code
runs up to 3 times faster than tcc's). Measured with an empty cache: ``sitstand
strategies`` 6.3 s with every source to tcc, 6.9 s above 100 kB, 8.2 s above 400 kB;
two long strength tests (a feasibility sweep, the weak-knee example) 77, 68 and 82 s
(98 s without tcc)."""
STALE_S = 600.0
"""A background compilation still pending after this long is taken as dead, s."""


def flags() -> tuple[str, ...]:
    """Compiler flags: :data:`FLAGS` (or ``$SITSTAND_CFLAGS``) and -fPIC -shared -w."""
    custom = os.environ.get("SITSTAND_CFLAGS")
    return (*(custom.split() if custom else FLAGS), *REQUIRED)


def _cpu() -> str:
    """This CPU's model and feature flags (what ``-march=native`` compiles for)."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return platform.processor() or platform.machine()
    keep = [ln for ln in lines if ln.startswith(("model name", "flags"))][:2]
    return "\n".join(keep) or platform.machine()


def _library(directory: Path, stem: str, name: str, source: bytes, used: tuple[str, ...]
             ) -> Path:
    key = " ".join(used) + ("\n" + _cpu() if "-march=native" in used else "")
    digest = hashlib.sha256(source + key.encode()).hexdigest()[:24]
    return directory / f"{stem}_{name}_{digest}.so"


def background_priority() -> str:
    """The background compiler's command prefix: the idle scheduling class where ``chrt``
    is installed (the compiler runs only while a core is idle, so that it never slows the
    build or solve that is waiting) and the lowest niceness."""
    return ("chrt -i 0 " if shutil.which("chrt") else "") + "nice -n 19 "


def _compile_later(cc: str, used: tuple[str, ...], source: bytes, library: Path) -> None:
    """Compile ``source`` into ``library`` in a low-priority background process.

    The source is kept beside the library until the compiler is done; a ``.pending``
    file (created exclusively) stops a second build from starting the same compilation.
    """
    pending = library.with_suffix(".pending")
    try:
        if time.time() - pending.stat().st_mtime > STALE_S:  # a compiler that was killed
            pending.unlink(missing_ok=True)
    except FileNotFoundError:
        pass
    try:
        fd = os.open(pending, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return
    os.close(fd)
    c_file = library.with_suffix(".c")
    c_file.write_bytes(source)
    out = library.with_suffix(f".{os.getpid()}.tmp")
    command = " ".join(shlex.quote(a) for a in (cc, *used, str(c_file), "-o", str(out), "-lm"))
    script = (f"{background_priority()}{command} && mv -f {shlex.quote(str(out))} "
              f"{shlex.quote(str(library))}; rm -f {shlex.quote(str(c_file))} "
              f"{shlex.quote(str(out))} {shlex.quote(str(pending))}")
    # Same session on purpose: with the kernel's autogroups a new session would get a
    # full share of the CPU whatever its niceness, and slow the build that is waiting.
    subprocess.Popen(["sh", "-c", script], stdin=subprocess.DEVNULL,
                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def quick_compiler() -> str | None:
    """The first tier's compiler (:data:`QUICK_COMPILER` or ``$SITSTAND_QUICK_CC``), if
    installed and the tiers are on (``$SITSTAND_CFLAGS`` unset)."""
    if "SITSTAND_CFLAGS" in os.environ:
        return None
    name = os.environ.get("SITSTAND_QUICK_CC", QUICK_COMPILER)
    return shutil.which(name) if name else None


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


def compile_functions(
    functions: list[ca.Function], stem: str = "sitstand",
    interpret_above: list[int | None] | None = None,
) -> list[ca.Function]:
    """The same functions, compiled to C (through the cache); unchanged if no compiler.

    Args:
        interpret_above: per function, a C source size (bytes) above which a build that
            does not find the function's optimised library uses the function as it is
            (CasADi's virtual machine) while the background compiler makes the library
            (module docstring); None: always compiled.

    Returns:
        one ``casadi.external`` per input function, same names and signatures (or the
        function itself where interpreted).
    """
    return compile_tracked(functions, stem, interpret_above)[0]


def compile_tracked(
    functions: list[ca.Function], stem: str = "sitstand",
    interpret_above: list[int | None] | None = None,
) -> tuple[list[ca.Function], tuple[Path, ...]]:
    """:func:`compile_functions`, and the optimised libraries this build did not find
    (it used the quick compiler, ``-O0`` or the virtual machine instead; the background
    compiler is making them): once they all exist, a new build of the same functions is
    faster, with the same numbers. Empty when every library was there (or without a
    compiler)."""
    cc = compiler()
    if cc is None:
        return functions, ()
    limits = interpret_above or [None] * len(functions)
    if len(limits) != len(functions):
        raise ValueError("interpret_above: one entry per function")
    try:
        return _compile(functions, stem, cc, limits)
    except (OSError, RuntimeError) as error:  # no writable cache, a compiler failure
        warnings.warn(f"JIT compilation skipped ({error}); using CasADi's virtual machine",
                      RuntimeWarning, stacklevel=2)
        return functions, ()


def _compile(functions: list[ca.Function], stem: str, cc: str, limits: list[int | None]
             ) -> tuple[list[ca.Function], tuple[Path, ...]]:
    used = flags()
    tiered = "SITSTAND_CFLAGS" not in os.environ
    fast = (*FAST_FLAGS, *REQUIRED)
    optimised = (*OPTIMISED_FLAGS, *REQUIRED)
    quick = quick_compiler()
    directory = cache_dir()
    libraries: list[Path | None] = []  # None: this function as it is (the VM)
    awaited: list[Path] = []  # the optimised libraries the background compiler makes
    jobs: list[tuple[subprocess.Popen[bytes], Path, Path]] = []
    with tempfile.TemporaryDirectory(dir=directory) as tmp:
        for f, limit in zip(functions, limits, strict=True):
            source = _source(f, tmp)
            library = _library(directory, stem, f.name(), source, used)
            command = [cc, *used]
            interpreted = limit is not None and len(source) > limit
            if quick is not None and len(source) > QUICK_ABOVE_BYTES:
                # the quick tier now, the optimised library later
                final = optimised if len(source) > TIERED_BYTES else used
                library = _library(directory, stem, f.name(), source, final)
                if not library.exists():
                    _compile_later(cc, final, source, library)
                    awaited.append(library)
                    library = _library(directory, stem, f.name(), source,
                                       (Path(quick).name, *REQUIRED))
                    command = [quick, *REQUIRED]
            elif tiered and (len(source) > TIERED_BYTES or interpreted):
                library = _library(directory, stem, f.name(), source, optimised)
                if not library.exists():
                    _compile_later(cc, optimised, source, library)
                    awaited.append(library)
                    library = _library(directory, stem, f.name(), source, fast)
                    command = [cc, *fast]
                    if interpreted and not library.exists():
                        libraries.append(None)
                        continue
            libraries.append(library)
            if library.exists():
                continue
            c_file = Path(tmp, f"{f.name()}.c")
            out = Path(tmp, library.name)
            process = subprocess.Popen([*command, str(c_file), "-o", str(out), "-lm"],
                                       stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
            jobs.append((process, out, library))
        for process, out, library in jobs:
            _, err = process.communicate()
            if process.returncode != 0:
                raise RuntimeError(f"C compilation failed: {err.decode()[:500]}")
            os.replace(out, library)
    return ([f if lib is None else ca.external(f.name(), str(lib))
             for f, lib in zip(functions, libraries)], tuple(awaited))
