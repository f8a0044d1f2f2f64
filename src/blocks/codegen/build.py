"""Compile generated C into a shared library in a cache folder, and load it with ctypes.

The library's file name carries a hash of everything that goes into it (sources, compiler,
flags, platform, and the host CPU the code is tuned for), so a changed model, compiler or CPU
builds a new file and never loads a stale one.  Two processes compiling at once are safe:
each compiles into its own temporary folder and renames the result into place atomically, so
a reader sees either no file or a whole one.

These libraries are only ever loaded on the machine that built them, so they are built for
its CPU (``-march=native``: an AVX2 vector holds four of the lockstep rows' doubles where an
SSE2 one holds two; a 250-row sweep chunk took 23 % less time) where the compiler
accepts that and says what it means, otherwise with the portable :data:`CFLAGS` alone.  The
FMU, a binary shipped to other machines, is built with :data:`CFLAGS` only
(:mod:`blocks.fmu.build`).

:func:`host_library` loads a library once per process and setting, and :func:`fallback_notice`
says once per process, in one line, what runs instead when one cannot be had.

The compiler is ``$CC`` (default ``gcc``); the cache folder is ``$BLOCKS_CACHE``, else
``$XDG_CACHE_HOME/blocks``, else ``~/.cache/blocks``.
"""
from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import platform
import shlex
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

from .once import cached_once

__all__ = ["BuildError", "cache_dir", "compiler", "compiler_message", "build_library", "load_library",
           "library_suffix", "host_tuning", "host_library", "fallback_notice", "CFLAGS"]

#: the flags the FMU is built with too: warnings are errors, so generated C stays clean; no
#: contraction of a*b + c into one fused multiply-add (clang's default where the CPU has FMA),
#: because the C must round each operation as numpy does: the runner's kernels are bit-identical
#: to numpy's, lockstep rows to lone rows, and the own sine and cosine's reduction is exact
CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fPIC", "-shared", "-Wall", "-Wextra", "-Werror")


class BuildError(RuntimeError):
    """The C could not be compiled or loaded (no compiler, a compile error, a bad library)."""


def cache_dir() -> Path:
    """Where compiled libraries are kept (created if missing)."""
    root = os.environ.get("BLOCKS_CACHE")
    if not root:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        root = os.path.join(base, "blocks")
    path = Path(root)
    path.mkdir(parents=True, exist_ok=True)
    return path


def compiler() -> list[str]:
    """The C compiler command: ``$CC`` split as a shell would, default ``gcc``."""
    return shlex.split(os.environ.get("CC") or "gcc")


def library_suffix() -> str:
    """File suffix of a shared library on this platform."""
    return ".dll" if sys.platform == "win32" else ".dylib" if sys.platform == "darwin" else ".so"


#: what the compiler proper is handed for the CPU: -m options (gcc), and the values after these
_TARGET_VALUE_OF = ("--param", "-target-cpu", "-target-feature", "-tune-cpu")


@functools.lru_cache(maxsize=None)
def host_tuning(cc: tuple[str, ...]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(flags, cpu) for compiler ``cc``: the flags that tune for this machine's CPU
    (``("-march=native",)``, or none where ``cc`` names its own ``-march``) and the target
    options the compiler expands them to (gcc: ``-march=znver3 -mavx2 ... --param
    l1-cache-size=32 ...``; clang: ``-target-cpu``, ``-target-feature``), which identify the
    CPU the code is built for.  ``((), ())`` when the compiler refuses ``-march=native`` or
    does not show what it means (then the portable flags alone are safe on any machine).

    The compiler's driver is asked with ``-###`` (it prints what it would run, compiling
    nothing: 2-5 ms here, against 19 ms for a trial compile), once per process and compiler;
    whether the compiler proper and the assembler accept it is tried only when a library is
    built (:func:`_accepts`).
    """
    own = any(part.startswith("-march=") for part in cc)
    flags = () if own else ("-march=native",)
    try:
        proc = subprocess.run([*cc, *flags, "-###", "-x", "c", "-c", os.devnull, "-o", os.devnull],
                              capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.SubprocessError, ValueError):
        return (), ()
    cpu: list[str] = []
    for line in (proc.stderr or "").splitlines() if proc.returncode == 0 else ():
        if "-march=" not in line and "-target-cpu" not in line:
            continue
        try:
            words = shlex.split(line)
        except ValueError:
            continue
        if "-march=native" in words:  # the driver passed it on unexpanded
            continue
        cpu += [w for i, w in enumerate(words)
                if w.startswith("-m") or (i and words[i - 1] in _TARGET_VALUE_OF)]
    if not cpu:
        return (), ()
    return flags, tuple(cpu)


@functools.lru_cache(maxsize=None)
def _accepts(cc: tuple[str, ...], flags: tuple[str, ...]) -> bool:
    """True if ``cc`` compiles and assembles a small function with ``flags`` (once per
    process: a compiler may expand -march=native to instructions its assembler lacks)."""
    with tempfile.TemporaryDirectory(prefix="blocks-cc-") as tmp:
        try:
            proc = subprocess.run([*cc, *CFLAGS, *flags, "-x", "c", "-", "-o", os.path.join(tmp, "t")],
                                  input="double f(const double *x) { return x[0] * x[1]; }\n",
                                  capture_output=True, text=True, timeout=60)
        except (OSError, subprocess.SubprocessError):
            return False
    return proc.returncode == 0


def build_library(name: str, sources: dict[str, str], compile_files: list[str],
                  flags: tuple[str, ...] = CFLAGS) -> Path:
    """Path of the shared library built from ``sources`` ({file name: text}), compiling the
    files named in ``compile_files`` with ``flags`` and the host CPU's (:func:`host_tuning`);
    built once per content hash.  For this machine only: the file is keyed by its CPU.

    Raises :class:`BuildError` with the compiler's message when it cannot be built.
    """
    try:
        return _build(name, sources, compile_files, flags)
    except OSError as exc:  # an unwritable cache folder, a full disk
        raise BuildError(f"cannot build {name} in the cache folder: {exc}") from None


def _target(name: str, sources: dict[str, str], compile_files: list[str], cc: list[str],
            flags: tuple[str, ...], cpu: tuple[str, ...]) -> Path:
    """The cache file of a library.  The host CPU's identity is part of the key because the
    cache folder may be shared by machines with different CPUs (a home folder on NFS, with
    Dask workers on other nodes): code built with -march=native on one may use instructions
    another lacks (a crash on an illegal instruction), so each CPU must get its own file."""
    key = hashlib.sha256()
    for part in (*cc, *flags, *compile_files, platform.machine(), sys.platform, *cpu):
        key.update(part.encode() + b"\0")
    for fname in sorted(sources):
        key.update(fname.encode() + b"\0" + sources[fname].encode() + b"\0")
    return cache_dir() / f"{name}-{key.hexdigest()[:20]}{library_suffix()}"


def _build(name: str, sources: dict[str, str], compile_files: list[str], flags: tuple[str, ...]) -> Path:
    cc = compiler()
    tuning, cpu = host_tuning(tuple(cc))
    target = _target(name, sources, compile_files, cc, flags + tuning, cpu)
    refused = target.with_name(target.name + ".refused")  # a tuned build of it failed before
    if tuning and (tuple(cc) in _tuning_failed or refused.exists()):
        tuning = cpu = ()
        target = _target(name, sources, compile_files, cc, flags, ())
    if target.exists():
        return target
    if tuning and not _accepts(tuple(cc), tuning):  # silently: the portable build instead
        tuning = cpu = ()
        target = _target(name, sources, compile_files, cc, flags, ())
        if target.exists():
            return target
    try:
        return _compile(name, sources, compile_files, cc, flags + tuning, target)
    except _CompilerFailed as exc:
        if not tuning:
            raise
        tuned_error = exc
    # the tuned build failed where the trial passed (say an assembler that lacks some vector
    # instructions only the large files use): the portable build gives the same numbers, only
    # slower; if it builds (else the source is at fault: its error is raised), it is what this
    # process builds from now on and what later ones load for this library (the marker), and
    # the user is told once
    portable = _target(name, sources, compile_files, cc, flags, ())
    if not portable.exists():
        _compile(name, sources, compile_files, cc, flags, portable)
    _tuning_failed.add(tuple(cc))
    refused.write_text(f"{tuned_error}\n")
    fallback_notice(f"a build for this CPU ({cc[0]} -march=native)", "built portably", tuned_error)
    return portable


class _CompilerFailed(BuildError):
    """The compiler ran and reported an error; not a timeout, a missing compiler or a signal,
    which other flags would not cure and which must leave no marker."""


#: compilers whose -march=native build failed in this process (they build portably from then on)
_tuning_failed: set[tuple[str, ...]] = set()


def _compile(name: str, sources: dict[str, str], compile_files: list[str], cc: list[str],
             flags: tuple[str, ...], target: Path) -> Path:
    """Compile into ``target`` (atomically); :class:`BuildError` with the compiler's message."""
    with tempfile.TemporaryDirectory(dir=target.parent, prefix=f".{name}-") as tmp:
        for fname, text in sources.items():
            Path(tmp, fname).write_text(text)
        out = Path(tmp, "lib" + library_suffix())
        cmd = [*cc, *flags, "-o", str(out), *compile_files, "-lm"]
        try:
            proc = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True, timeout=300)
        except (OSError, subprocess.SubprocessError) as exc:
            raise BuildError(f"cannot run the C compiler '{cc[0]}' (set CC to one): {exc}") from None
        if proc.returncode != 0 or not out.exists():
            failure = _CompilerFailed if proc.returncode > 0 else BuildError  # < 0: a signal
            raise failure(f"compiling {name} with '{cc[0]}' failed: {compiler_message(proc)}")
        os.replace(out, target)  # atomic: another process sees no file or the whole one
    return target


def compiler_message(proc: subprocess.CompletedProcess) -> str:
    """The line of a failed compiler run worth showing: its first error, else its first line,
    else its exit status (a compiler that printed nothing)."""
    lines = [line.strip() for line in (proc.stderr or proc.stdout or "").splitlines() if line.strip()]
    return next((line for line in lines if "error" in line),
                lines[0] if lines else f"exit status {proc.returncode}, no message")


def load_library(path: Path) -> ctypes.CDLL:
    """ctypes handle of a built library; :class:`BuildError` if it does not load."""
    try:
        return ctypes.CDLL(str(path))
    except OSError as exc:
        raise BuildError(f"cannot load the compiled library {path}: {exc}") from None


def host_library(name: str, sources: dict[str, str], compile_files: list[str]) -> ctypes.CDLL:
    """The loaded library of :func:`build_library`, had once per process for the same sources,
    ``$CC`` and ``$BLOCKS_CACHE``; raises :class:`BuildError` when it cannot be had (again at
    every call, without trying again: a process does not compile a failing build twice)."""
    found = _host_library(name, tuple(sorted(sources.items())), tuple(compile_files),
                          (os.environ.get("CC"), os.environ.get("BLOCKS_CACHE")))
    if isinstance(found, BuildError):
        raise found
    return found


@cached_once  # threads that start at once (a sweep's chunks) build and load it once, not each
def _host_library(name: str, sources: tuple, compile_files: tuple, setting: tuple):
    """The library, or the BuildError that stopped it (``setting``: $CC and $BLOCKS_CACHE)."""
    try:
        return load_library(build_library(name, dict(sources), list(compile_files)))
    except BuildError as exc:
        return exc


_noticed: set[str] = set()
_notice_lock = threading.Lock()  # chunks on threads may all find a library missing at once


def fallback_notice(what: str, instead: str, exc: BuildError) -> None:
    """``blocks: <what> unavailable, <instead> (<why>)`` on stderr in one line, once per
    process for each ``what``: a run without a library goes on, but not silently."""
    with _notice_lock:
        if what in _noticed:
            return
        _noticed.add(what)
    print(f"blocks: {what} unavailable, {instead} ({exc})", file=sys.stderr)
