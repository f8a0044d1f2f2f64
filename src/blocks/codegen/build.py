"""Compile generated C into a shared library in a cache folder, and load it with ctypes.

The library's file name carries a hash of everything that goes into it (sources, compiler,
flags, platform), so a changed model or compiler builds a new file and never loads a stale
one.  Two processes compiling at once are safe: each compiles into its own temporary folder
and renames the result into place atomically, so a reader sees either no file or a whole one.

The compiler is ``$CC`` (default ``gcc``); the cache folder is ``$BLOCKS_CACHE``, else
``$XDG_CACHE_HOME/blocks``, else ``~/.cache/blocks``.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

__all__ = ["BuildError", "cache_dir", "compiler", "compiler_message", "build_library", "load_library",
           "library_suffix", "CFLAGS"]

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


def build_library(name: str, sources: dict[str, str], compile_files: list[str],
                  flags: tuple[str, ...] = CFLAGS) -> Path:
    """Path of the shared library built from ``sources`` ({file name: text}), compiling the
    files named in ``compile_files`` with ``flags``; built once per content hash.

    Raises :class:`BuildError` with the compiler's message when it cannot be built.
    """
    try:
        return _build(name, sources, compile_files, flags)
    except OSError as exc:  # an unwritable cache folder, a full disk
        raise BuildError(f"cannot build {name} in the cache folder: {exc}") from None


def _build(name: str, sources: dict[str, str], compile_files: list[str], flags: tuple[str, ...]) -> Path:
    cc = compiler()
    key = hashlib.sha256()
    for part in (*cc, *flags, *compile_files, platform.machine(), sys.platform):
        key.update(part.encode() + b"\0")
    for fname in sorted(sources):
        key.update(fname.encode() + b"\0" + sources[fname].encode() + b"\0")
    target = cache_dir() / f"{name}-{key.hexdigest()[:20]}{library_suffix()}"
    if target.exists():
        return target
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
            raise BuildError(f"compiling {name} with '{cc[0]}' failed: {compiler_message(proc)}")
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
