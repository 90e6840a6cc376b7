"""Compile CasADi functions to C once and keep the shared libraries (a content-addressed cache).

CasADi's own JIT compiles on every build. Here each function is code-generated into its
own C file; the file's SHA-256 (with the compiler flags) names a shared library in the
cache directory (``$SITSTAND_CACHE`` or ``~/.cache/sitstand/jit``). Missing libraries are
compiled concurrently (one compiler process per function, so the largest function sets
the wall time), each written under a temporary name and renamed, so parallel builds do
not collide; then they are loaded with ``casadi.external``. A later build of the same
structure costs a ``dlopen`` (and the code generation of the functions without a recipe).

Recipes: the code generation is most of a later build's cost (the aided-spring's span
Hessian: 812 kB of C in 134–141 ms). A function mapped over samples
(:func:`map_function`) carries a *recipe*, what determines its C: the map's arguments
and the serialisation of the per-sample function (29 ms for that Hessian, deterministic
from process to process), with CasADi's version and the code generator's options. The
first build writes, beside the libraries, which source the recipe gave (its SHA-256 and
size); a later build that finds it, and the library that source names, loads the
library without generating anything. Where the library is missing, the source is
generated as before (and a recipe that named another source is rewritten).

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
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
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


def _library(directory: Path, stem: str, name: str, source: str, used: tuple[str, ...]
             ) -> Path:
    """The library of the C source whose SHA-256 is ``source`` (hex), compiled with
    ``used``."""
    key = " ".join(used) + ("\n" + _cpu() if "-march=native" in used else "")
    digest = hashlib.sha256((source + key).encode()).hexdigest()[:24]
    return directory / f"{stem}_{name}_{digest}.so"


@dataclass(frozen=True)
class MappedFunction:
    """A per-sample function mapped over samples, with its recipe (module docstring).

    The map itself (:attr:`function`) is made when first asked for: a build that finds
    its library by the recipe never needs it (CasADi took 86 ms to map the aided-spring's
    probe over the dense grid's 1 991 samples).

    Attributes:
        per_sample: the function mapped.
        name: the map's name.
        count: samples, one after the other (a serial loop).
        shared: inputs that are the same for every sample (given once).
        summed: outputs summed over the samples (the others side by side, one column
            block a sample).
    """

    per_sample: ca.Function
    name: str
    count: int
    shared: tuple[int, ...]
    summed: tuple[int, ...]

    @cached_property
    def function(self) -> ca.Function:
        """The map as one function, its inputs and outputs named as the per-sample
        function's."""
        f = self.per_sample
        m = f.map(f"{self.name}_map", "serial", self.count, list(self.shared),
                  list(self.summed))
        args = [ca.MX.sym(m.name_in(i), m.sparsity_in(i)) for i in range(m.n_in())]
        return ca.Function(self.name, args, m.call(args),
                           [f.name_in(i) for i in range(f.n_in())],
                           [f.name_out(i) for i in range(f.n_out())])

    def recipe(self) -> bytes:
        """What determines the function's C source: the map's arguments and the
        per-sample function's serialisation."""
        head = repr(("serial map", self.name, self.count, self.shared, self.summed)).encode()
        return head + b"\n" + self.per_sample.serialize().encode()

    def signature(self) -> tuple[list[ca.Sparsity], list[ca.Sparsity]]:
        """The map's input and output sparsity, from the per-sample function's (a shared
        input or a summed output as it is, the others repeated side by side)."""
        f = self.per_sample

        def side_by_side(sp: ca.Sparsity, once: bool) -> ca.Sparsity:
            return sp if once else ca.repmat(sp, 1, self.count)

        return ([side_by_side(f.sparsity_in(i), i in self.shared) for i in range(f.n_in())],
                [side_by_side(f.sparsity_out(i), i in self.summed) for i in range(f.n_out())])


def map_function(f: ca.Function, name: str, count: int, shared: list[int],
                 summed: list[int]) -> MappedFunction:
    """``f`` over ``count`` samples in a serial loop, as one function named ``name``
    (:class:`MappedFunction`, whose ``function`` is the map).

    Args:
        shared: inputs that are the same for every sample (given once).
        summed: outputs summed over the samples (the others side by side, one column
            block a sample).
    """
    return MappedFunction(f, name, count, tuple(shared), tuple(summed))


_CODEGEN_OPTIONS = {"with_header": False}
_RECIPES = b"sitstand recipes 1"  # the recipe files' format; a new one: new files


def _recipe_file(directory: Path, stem: str, name: str, recipe: bytes) -> Path:
    casadi = f"{ca.CasadiMeta.version()} {ca.CasadiMeta.git_revision()}"  # its code generator
    key = b"\n".join((_RECIPES, casadi.encode(), repr(_CODEGEN_OPTIONS).encode(), recipe))
    return directory / f"{stem}_{name}_{hashlib.sha256(key).hexdigest()[:24]}.recipe"


def _recipe_source(path: Path) -> tuple[str, int] | None:
    """The (SHA-256, size) of the source a recipe file names, or None."""
    try:
        digest, size = path.read_text().split()
        return digest, int(size)
    except (OSError, ValueError):
        return None


def _write_recipe(path: Path, digest: str, size: int) -> None:
    """Best effort: without it (a read-only cache) the next build generates the C."""
    partial = path.with_suffix(f".{os.getpid()}.tmp")
    try:
        partial.write_text(f"{digest} {size}\n")
        os.replace(partial, path)  # atomic: a parallel build reads the old file or the new
    except OSError:
        partial.unlink(missing_ok=True)


class _StaleRecipe(RuntimeError):
    """A recipe named a library that is not the function's (another signature)."""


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
    gen = ca.CodeGenerator(f"{function.name()}.c", dict(_CODEGEN_OPTIONS))
    gen.add(function)
    gen.generate(tmp + os.sep)
    return Path(tmp, f"{function.name()}.c").read_bytes()


def compile_functions(
    functions: list[ca.Function | MappedFunction], stem: str = "sitstand",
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
        function itself where interpreted; a :class:`MappedFunction`'s ``function``).
    """
    return compile_tracked(functions, stem, interpret_above)[0]


def compile_tracked(
    functions: list[ca.Function | MappedFunction], stem: str = "sitstand",
    interpret_above: list[int | None] | None = None,
) -> tuple[list[ca.Function], tuple[Path, ...]]:
    """:func:`compile_functions`, and the optimised libraries this build did not find
    (it used the quick compiler, ``-O0`` or the virtual machine instead; the background
    compiler is making them): once they all exist, a new build of the same functions is
    faster, with the same numbers. Empty when every library was there (or without a
    compiler)."""
    cc = compiler()
    if cc is None:
        return [_plain(item) for item in functions], ()
    limits = interpret_above or [None] * len(functions)
    if len(limits) != len(functions):
        raise ValueError("interpret_above: one entry per function")
    try:
        try:
            return _compile(functions, stem, cc, limits)
        except _StaleRecipe:  # generate every source, and write the recipes anew
            return _compile(functions, stem, cc, limits, read_recipes=False)
    except (OSError, RuntimeError) as error:  # no writable cache, a compiler failure
        warnings.warn(f"JIT compilation skipped ({error}); using CasADi's virtual machine",
                      RuntimeWarning, stacklevel=2)
        return [_plain(item) for item in functions], ()


def _plain(item: ca.Function | MappedFunction) -> ca.Function:
    return item.function if isinstance(item, MappedFunction) else item


def _name(item: ca.Function | MappedFunction) -> str:
    return item.name if isinstance(item, MappedFunction) else item.name()


def _final_flags(size: int, limit: int | None, quick: str | None, tiered: bool,
                 used: tuple[str, ...], optimised: tuple[str, ...]) -> tuple[str, ...]:
    """The flags of a source's final library (the one a build uses once it exists):
    the background tier's for a large source (or one that may be interpreted), else
    :func:`flags`."""
    if quick is not None and size > QUICK_ABOVE_BYTES:
        return optimised if size > TIERED_BYTES else used
    if tiered and (size > TIERED_BYTES or (limit is not None and size > limit)):
        return optimised
    return used


def _compile(functions: Sequence[ca.Function | MappedFunction], stem: str, cc: str,
             limits: list[int | None], read_recipes: bool = True,
             ) -> tuple[list[ca.Function], tuple[Path, ...]]:
    """``read_recipes``: False to generate every source (and write the recipes)."""
    used = flags()
    tiered = "SITSTAND_CFLAGS" not in os.environ
    fast = (*FAST_FLAGS, *REQUIRED)
    optimised = (*OPTIMISED_FLAGS, *REQUIRED)
    quick = quick_compiler()
    directory = cache_dir()
    libraries: list[Path | None] = []  # None: this function as it is (the VM)
    awaited: list[Path] = []  # the optimised libraries the background compiler makes
    jobs: list[tuple[subprocess.Popen[bytes], Path, Path]] = []
    recipe_files: list[Path | None] = []  # where a library came from a recipe alone
    with tempfile.TemporaryDirectory(dir=directory) as tmp:
        for item, limit in zip(functions, limits, strict=True):
            name = _name(item)
            recipe = (_recipe_file(directory, stem, name, item.recipe())
                      if isinstance(item, MappedFunction) else None)
            known = _recipe_source(recipe) if recipe is not None and read_recipes else None
            if known is not None:  # the source's library, if it exists: no source needed
                final = _final_flags(known[1], limit, quick, tiered, used, optimised)
                library = _library(directory, stem, name, known[0], final)
                if library.exists():
                    libraries.append(library)
                    recipe_files.append(recipe)
                    continue
            recipe_files.append(None)
            f = _plain(item)
            source = _source(f, tmp)
            digest = hashlib.sha256(source).hexdigest()
            if recipe is not None and known != (digest, len(source)):
                _write_recipe(recipe, digest, len(source))
            final = _final_flags(len(source), limit, quick, tiered, used, optimised)
            library = _library(directory, stem, f.name(), digest, final)
            command = [cc, *used]
            interpreted = limit is not None and len(source) > limit
            if quick is not None and len(source) > QUICK_ABOVE_BYTES:
                # the quick tier now, the optimised library later
                if not library.exists():
                    _compile_later(cc, final, source, library)
                    awaited.append(library)
                    library = _library(directory, stem, f.name(), digest,
                                       (Path(quick).name, *REQUIRED))
                    command = [quick, *REQUIRED]
            elif tiered and (len(source) > TIERED_BYTES or interpreted):
                if not library.exists():
                    _compile_later(cc, optimised, source, library)
                    awaited.append(library)
                    library = _library(directory, stem, f.name(), digest, fast)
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
    loaded = []
    for item, found, recipe in zip(functions, libraries, recipe_files, strict=True):
        if found is None:
            loaded.append(_plain(item))
            continue
        name = _name(item)
        if recipe is None or not isinstance(item, MappedFunction):
            loaded.append(ca.external(name, str(found)))
            continue
        try:  # a library found by its recipe alone: checked against the map's signature
            external = ca.external(name, str(found))
            same = _has_signature(external, *item.signature())
        except RuntimeError:  # CasADi's: not this function's symbols
            same = False
        if not same:
            recipe.unlink(missing_ok=True)  # a file of sitstand's own cache
            raise _StaleRecipe(f"{recipe.name}: not {name}'s library")
        loaded.append(external)
    return loaded, tuple(awaited)


def _has_signature(f: ca.Function, inputs: list[ca.Sparsity], outputs: list[ca.Sparsity]
                   ) -> bool:
    """``f`` has these inputs and outputs (shapes and sparsity: a recipe's check)."""
    return (f.n_in() == len(inputs) and f.n_out() == len(outputs)
            and all(f.sparsity_in(i) == sp for i, sp in enumerate(inputs))
            and all(f.sparsity_out(i) == sp for i, sp in enumerate(outputs)))
