"""Compile generated C into a shared library in a cache folder, and load it with ctypes.

The library's file name carries a hash of everything that goes into it (sources, the
compiler and what ``$CC --version`` says of it, flags, platform, and the host CPU the code is
tuned for), so a changed model, compiler or CPU builds a new file and never loads a stale one.
Two processes compiling at once are safe: each compiles into its own temporary folder and
renames the result into place atomically, so a reader sees either no file or a whole one.

Only code this cache built is loaded.  The folder is created private (0700); one of ours
that others may write is made private again and emptied of its libraries, and one that
another user owns is not loaded from at all (:func:`cache_dir`: the libraries are then built
in a private folder of the process, with a one-line notice).  A
freshly built library is first loaded in a child process, which asks a small probe compiled
into it with the same flags (:data:`IEEE_FLAGS`) whether its arithmetic is IEEE, and whether
loading it left the loader's arithmetic IEEE (gcc's crtfastmath.o sets flush-to-zero on the
thread that loads a library it is linked into, for good: no refusal after loading could undo
that); one that fails is never put in the cache, and this process never loads it.  Each
library is recorded with the sha256 of its bytes beside it (``<file>.sha256``) once checked,
and a file that does not match its record (truncated, corrupted, replaced, or from an older
blocks) is rebuilt, with a notice, before anything loads it.  Through :func:`host_library`, a
loaded library must also show the struct layout its ctypes mirrors expect
(:mod:`blocks.codegen.layout`) and the symbols its caller declares; otherwise it is not used
and the run says so in one line and falls back.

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

import atexit
import ctypes
import functools
import hashlib
import os
import platform
import re
import shlex
import shutil
import stat
import subprocess
import sys
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path

from .csource import c_file
from .layout import LayoutMismatch, check_layout, with_layout_tables
from .once import cached_once

__all__ = ["BuildError", "cache_dir", "compiler", "compiler_identity", "compiler_message",
           "build_library", "load_library", "library_suffix", "host_tuning", "host_library",
           "fallback_notice", "CFLAGS", "IEEE_FLAGS", "LibrarySource", "library_of_symbol"]

#: IEEE 754 semantics whatever ``$CC`` holds: they come after the user's words, and the last
#: word wins.  -ffast-math (or -ffinite-math-only alone) lets the compiler take every value as
#: finite, so the divergence checks (x * 0 is NaN for inf, isfinite) are compiled away and a
#: diverging run goes on to its end; reassociation and reciprocals change the bits.  gcc 12's
#: -fno-fast-math alone leaves what -funsafe-math-optimizations turned on, and its
#: crtfastmath.o (linked into a -shared library, it sets flush-to-zero for the process that
#: loads it), hence both.  Measured with gcc 12: after either of -ffast-math, -Ofast,
#: -funsafe-math-optimizations, -ffinite-math-only, -fassociative-math, -freciprocal-math,
#: -fno-signed-zeros, -fno-trapping-math or -ffp-contract=fast, the engine's machine code is
#: byte for byte that of the default build.  What flags cannot undo (a wrapper that appends its
#: own) the probe of every library finds in a child process when it is built (:func:`_check_ieee`).
IEEE_FLAGS = ("-fno-fast-math", "-fno-unsafe-math-optimizations")

#: the flags the FMU is built with too: IEEE arithmetic (:data:`IEEE_FLAGS`); warnings are
#: errors, so generated C stays clean; no contraction of a*b + c into one fused multiply-add
#: (clang's default where the CPU has FMA; after IEEE_FLAGS, so that no -fno-fast-math resets
#: it), because the C must round each operation as numpy does: the runner's kernels are
#: bit-identical to numpy's, lockstep rows to lone rows, and the own sine and cosine's
#: reduction is exact
CFLAGS = ("-std=c99", "-O2", *IEEE_FLAGS, "-ffp-contract=off", "-fPIC", "-shared", "-Wall",
          "-Wextra", "-Werror")


class BuildError(RuntimeError):
    """The C could not be compiled or loaded (no compiler, a compile error, a bad library)."""


def cache_dir() -> Path:
    """Where compiled libraries are kept: ``$BLOCKS_CACHE``, else ``$XDG_CACHE_HOME/blocks``,
    else ``~/.cache/blocks``, created private (0700) if missing, with the parents it creates
    (as the XDG base directory specification asks of a missing base folder).

    Whoever can write the folder could put a library there under the name blocks would load.
    A folder of ours that others may write (group or other write bit: say made under umask
    002) is made 0700 again and the cache's files in it are removed, with a one-line notice:
    they may have been replaced, digest and all; they are built again as needed.  A folder
    another user owns is refused and nothing in it is loaded: the libraries are then built in
    a private temporary folder of this process (removed at exit), with a one-line notice that
    says how to fix it.  This rather than numpy: the run asked for the compiled engine and
    gets it with the same bits, only the compiler's seconds once per process are lost, where
    numpy would run the paper loop hundreds of times slower for a folder's owner.  (The
    folders above it are not checked.)
    """
    root = os.environ.get("BLOCKS_CACHE")
    if not root:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        root = os.path.join(base, "blocks")
    path = Path(root)
    _make_private_dirs(path)
    unsafe = _not_ours(path)
    if unsafe is not None and _owned_by_us(os.stat(path)):
        unsafe = _take_back(path)
    if unsafe is None:
        return path
    private = _private_cache()
    _notice_once(f"cache {path}", f"blocks: the cache folder {path} {unsafe}, so nothing in it is "
                 f"loaded; building in {private} for this process instead (make the folder "
                 f"yours and not writable by others, or set BLOCKS_CACHE to one that is)")
    return private


def _make_private_dirs(path: Path) -> None:
    """``path`` and its missing parents, each made 0700 (``mkdir(parents=True)`` gives the
    parents the umask's mode)."""
    missing = []
    while not path.exists() and path.parent != path:
        missing.append(path)
        path = path.parent
    for folder in reversed(missing):
        folder.mkdir(mode=0o700, exist_ok=True)


#: the cache's own files: a library (``<name>-<20 hex digits of its key><suffix>``), its
#: digest record and its marker of a failed tuned build; nothing else in a folder is removed
_CACHE_FILE = re.compile(r".+-[0-9a-f]{20}\.(so|dylib|dll)(\.sha256|\.refused)?")


def _take_back(path: Path) -> str | None:
    """Make our cache folder ``path``, which others may write, private (0700) and remove the
    cache's files in it, saying so in one line; None when done, else why it could not be."""
    mode = stat.S_IMODE(os.stat(path).st_mode)
    try:
        os.chmod(path, 0o700)  # first: nobody else can add a file once it is done
        stale = [entry for entry in path.iterdir() if _CACHE_FILE.fullmatch(entry.name)]
        for entry in stale:
            entry.unlink(missing_ok=True)
    except OSError as exc:
        return f"is writable by others (mode {mode:04o}) and cannot be made private ({exc})"
    libraries = sum(entry.name.endswith(library_suffix()) for entry in stale)
    _notice_once(f"cache {path}", f"blocks: the cache folder {path} was writable by others (mode "
                 f"{mode:04o}): made it private (0700) and removed the {libraries} "
                 f"{'library' if libraries == 1 else 'libraries'} in it, which others could "
                 "have replaced")
    return None


def _owned_by_us(st: os.stat_result) -> bool:
    return not hasattr(os, "getuid") or st.st_uid == os.getuid()


def _not_ours(path: Path) -> str | None:
    """Why a file or folder may hold what someone else put there (another owner, or write
    access for group or others), or None."""
    st = os.stat(path)
    if not _owned_by_us(st):
        return f"belongs to another user (uid {st.st_uid})"
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        return f"is writable by others (mode {stat.S_IMODE(st.st_mode):04o})"
    return None


@cached_once
def _private_cache() -> Path:
    """This process's own cache folder (0700, an unguessable name), removed at its exit."""
    path = Path(tempfile.mkdtemp(prefix="blocks-cache-"))
    owner = os.getpid()  # not by a forked child that inherits the handler

    def remove() -> None:
        if os.getpid() == owner:
            shutil.rmtree(path, ignore_errors=True)

    atexit.register(remove)
    return path


def compiler() -> list[str]:
    """The C compiler command: ``$CC`` split as a shell would, default ``gcc``."""
    return shlex.split(os.environ.get("CC") or "gcc")


@functools.lru_cache(maxsize=None)
def compiler_identity(cc: tuple[str, ...]) -> str:
    """What ``cc --version`` prints (gcc and clang: name, version, build), asked once per
    process and compiler, for the cache key: an upgraded compiler behind the same ``$CC``
    builds new libraries.  The exit status and message where it fails (the build then fails
    and says why)."""
    try:
        proc = subprocess.run([*cc, "--version"], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.SubprocessError, ValueError) as exc:
        return f"cannot run: {exc}"
    return f"{proc.returncode}\n{proc.stdout}\n{proc.stderr}"


def library_suffix() -> str:
    """File suffix of a shared library on this platform."""
    return ".dll" if sys.platform == "win32" else ".dylib" if sys.platform == "darwin" else ".so"


#: what the compiler proper is handed for the CPU: -m options (gcc), and the values after these
_TARGET_VALUE_OF = ("--param", "-target-cpu", "-target-feature", "-tune-cpu")


@functools.lru_cache(maxsize=None)
def host_tuning(cc: tuple[str, ...]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(flags, cpu) for compiler ``cc``: the flags that tune for this machine's CPU
    (``("-march=native",)``, or none where ``cc`` names its own ``-march``) and the target
    options the compiler expands them to (gcc: ``-march=znver3 -mavx2 … --param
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


_IEEE_PROBE_FILE = "blocks_ieee_probe.c"
_IEEE_PROBE_C = c_file(_IEEE_PROBE_FILE)
_IEEE_PROBE_VALUES = (float("inf"), float("nan"), 2.0 ** -1022, 2.0 ** 53, 1.0, 1 + 2.0 ** -30,
                      1 + 2.0 ** -29, -0.0, 5.0, 3.0)
#: what each bit of the probe's answer says is not IEEE
_IEEE_FAILURES = {1: "infinity and NaN are taken for finite numbers (-ffinite-math-only)",
                  2: "subnormal numbers are flushed to zero",
                  4: "additions are reassociated", 8: "a*b + c is fused",
                  16: "division is by a reciprocal", 32: "the sign of zero is lost",
                  64: "loading it sets flush-to-zero for the process that loads it (crtfastmath.o)"}
#: the child of :func:`_check_ieee`: the standard library only (it runs as ``python -I -S``)
_IEEE_CHILD = r"""
import ctypes, sys
values = [float.fromhex(v) for v in sys.argv[2:]]
lib = ctypes.CDLL(sys.argv[1])
probe = lib.blocks_ieee_probe
probe.argtypes, probe.restype = [ctypes.POINTER(ctypes.c_double)], ctypes.c_long
failed = probe((ctypes.c_double * len(values))(*values))
tiny = values[2]  # 2^-1022, from the command line: not folded at compile time
print(failed | (64 if tiny * 0.5 == 0.0 else 0))
"""


def build_library(name: str, sources: dict[str, str], compile_files: list[str],
                  flags: tuple[str, ...] = CFLAGS) -> Path:
    """Path of the shared library built from ``sources`` ({file name: text}), compiling the
    files named in ``compile_files`` with ``flags`` and the host CPU's (:func:`host_tuning`);
    built once per content hash.  For this machine only: the file is keyed by its CPU.  An
    IEEE probe is compiled in with the same flags and asked in a child process before the
    library is put in the cache (:func:`_check_ieee`).

    Raises :class:`BuildError` with the compiler's message when it cannot be built, or with
    what is not IEEE when its arithmetic is not (nothing is then cached: a later process
    builds and checks it again, so a wrapper that is fixed is seen at once).
    """
    sources = {**sources, _IEEE_PROBE_FILE: _IEEE_PROBE_C}
    compile_files = [*compile_files, _IEEE_PROBE_FILE]
    try:
        return _build(name, sources, compile_files, flags)
    except OSError as exc:  # an unwritable cache folder, a full disk
        raise BuildError(f"cannot build {name} in the cache folder: {exc}") from None


#: what a library in the cache has been through, part of every key: libraries cached by a
#: blocks that did less (the first did not check IEEE in a child process, so one that sets
#: flush-to-zero when loaded may be among them) have other names and are never loaded, and
#: two versions sharing a cache do not rebuild each other's files
_CACHE_FORMAT = "built, IEEE checked in a child process, digest recorded"


def _target(name: str, sources: dict[str, str], compile_files: list[str], cc: list[str],
            flags: tuple[str, ...], cpu: tuple[str, ...]) -> Path:
    """The cache file of a library.  The host CPU's identity is part of the key because the
    cache folder may be shared by machines with different CPUs (a home folder on NFS, with
    Dask workers on other nodes): code built with -march=native on one may use instructions
    another lacks (a crash on an illegal instruction), so each CPU must get its own file."""
    key = hashlib.sha256()
    for part in (_CACHE_FORMAT, *cc, compiler_identity(tuple(cc)), *flags, *compile_files,
                 platform.machine(), sys.platform, *cpu):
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
    if _intact(target):
        return target
    if tuning and not _accepts(tuple(cc), tuning):  # silently: the portable build instead
        tuning = cpu = ()
        target = _target(name, sources, compile_files, cc, flags, ())
        if _intact(target):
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
    if not _intact(portable):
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


def _digest_file(target: Path) -> Path:
    return target.with_name(target.name + ".sha256")


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _intact(target: Path) -> bool:
    """True if ``target`` is a library this cache built: a file of this user that others
    cannot write, whose sha256 is the one recorded when it was built and checked.  A file that
    is there but is not (truncated, corrupted, replaced, built by an older blocks that kept no
    record) is to be built again, and the user is told once in one line; none of it is
    loaded."""
    try:
        unsafe = _not_ours(target)
    except FileNotFoundError:
        return False
    if unsafe is None:
        try:
            recorded = _digest_file(target).read_text().strip()
        except FileNotFoundError:
            unsafe = "has no recorded digest"
        else:
            if recorded == _sha256(target):
                return True
            unsafe = "does not match its recorded digest (truncated, corrupted or replaced)"
    _notice_once(f"rebuild {target}", f"blocks: the cached library {target.name} {unsafe}; "
                 "building it again")
    return False


def _compile(name: str, sources: dict[str, str], compile_files: list[str], cc: list[str],
             flags: tuple[str, ...], target: Path) -> Path:
    """Compile into ``target`` (atomically, its IEEE arithmetic checked and its digest recorded
    first); :class:`BuildError` with the compiler's message or what is not IEEE."""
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
        os.chmod(out, 0o755)  # whatever the umask: a file others may write is not loaded
        _check_ieee(out, name)
        digest = Path(tmp, "digest")
        digest.write_text(_sha256(out) + "\n")
        # the record first: a reader that sees the new library sees its record too (or a newer
        # one of another process's build, which at worst makes it build once more)
        os.replace(digest, _digest_file(target))
        os.replace(out, target)  # atomic: another process sees no file or the whole one
    return target


def _check_ieee(library: Path, name: str) -> None:
    """Load ``library`` in a child process and ask its IEEE probe; :class:`BuildError` saying
    what is not IEEE, or why it could not be asked.

    A child rather than this process because loading runs the library's constructors, and
    crtfastmath.o's (gcc links it into a -shared library built with -ffast-math) sets
    flush-to-zero and denormals-are-zero in the loading thread's MXCSR (and threads started
    from it later inherit it): refused after that, the library would still have made numpy's
    fallback flush subnormals.  Saving and restoring the FP environment around the load
    (fegetenv/fesetenv through ctypes) would undo the one thing crtfastmath.o is known to do,
    and still run unchecked code in this process; looking for its ``set_fast_math`` symbol
    fails on a stripped library.  A child sees whatever the constructors do, and keeps it.
    The child costs one Python start-up per build (-I -S: without
    site; 0.12-0.16 s measured on the busy 2-core machine, next to the compiler's seconds),
    none per load."""
    values = [v.hex() for v in _IEEE_PROBE_VALUES]
    try:
        proc = subprocess.run([sys.executable, "-I", "-S", "-c", _IEEE_CHILD, str(library), *values],
                              capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.SubprocessError) as exc:
        raise BuildError(f"cannot check the arithmetic of {name}: {exc}") from None
    answer = proc.stdout.strip()
    if proc.returncode != 0 or not answer.isdigit():
        said = [line for line in proc.stderr.splitlines() if line.strip()]  # the exception last
        why = f"signal {-proc.returncode}" if proc.returncode < 0 else (
            said[-1].strip() if said else f"exit status {proc.returncode}, answer {answer!r}")
        raise BuildError(f"the compiled library {name} does not load in a child process: {why}")
    if int(answer):
        raise _not_ieee(name, int(answer))


def _not_ieee(library: str, failed: int) -> BuildError:
    """The error for a library whose IEEE probe answered ``failed`` (bits of _IEEE_FAILURES)."""
    what = "; ".join(text for bit, text in _IEEE_FAILURES.items() if failed & bit)
    return BuildError(f"the compiled library {library} does not do IEEE arithmetic ({what}): "
                      f"flags such as -ffast-math reach the compiler after blocks' own (a "
                      f"wrapper in CC?)")


def compiler_message(proc: subprocess.CompletedProcess) -> str:
    """The line of a failed compiler run worth showing: its first error, else its first line,
    else its exit status (a compiler that printed nothing)."""
    lines = [line.strip() for line in (proc.stderr or proc.stdout or "").splitlines() if line.strip()]
    return next((line for line in lines if "error" in line),
                lines[0] if lines else f"exit status {proc.returncode}, no message")


def load_library(path: Path) -> ctypes.CDLL:
    """ctypes handle of a library of :func:`build_library` (checked IEEE in a child process
    when built), once its IEEE probe shows IEEE arithmetic here too (in this process's
    floating-point environment); :class:`BuildError` if it does not load or does not show it."""
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as exc:
        raise BuildError(f"cannot load the compiled library {path}: {exc}") from None
    try:
        probe = lib.blocks_ieee_probe
    except AttributeError:
        raise BuildError(f"the library {path} has no IEEE probe: not built by blocks") from None
    probe.argtypes, probe.restype = [ctypes.POINTER(ctypes.c_double)], ctypes.c_long
    failed = probe((ctypes.c_double * len(_IEEE_PROBE_VALUES))(*_IEEE_PROBE_VALUES))
    if failed:
        raise _not_ieee(path.name, failed)
    return lib


def host_library(name: str, sources: dict[str, str], compile_files: list[str], *,
                 mirrors=(), declare=None) -> ctypes.CDLL:
    """The loaded library of :func:`build_library`, had once per process for the same sources,
    ``$CC`` and ``$BLOCKS_CACHE``; raises :class:`BuildError` when it cannot be had (again at
    every call, without trying again: a process does not compile a failing build twice).

    ``mirrors`` (``((c_file, ((c_struct, ctypes_class), ...)), ...)``) are the structs Python
    fills: their layout is compiled into the files and checked at load
    (:mod:`blocks.codegen.layout`).  ``declare(lib)``, if given, sets the entry points' types
    once; a symbol it does not find is a BuildError, not a crash.
    """
    found = _host_library(name, tuple(sorted(sources.items())), tuple(compile_files),
                          tuple((f, tuple(structs)) for f, structs in mirrors), declare,
                          (os.environ.get("CC"), os.environ.get("BLOCKS_CACHE")))
    if isinstance(found, BuildError):
        raise found
    return found


@dataclass(frozen=True, eq=False)
class LibrarySource:
    """A loaded library's C as :func:`host_library` built it: ``sources`` ({file: text}, the
    layout tables not appended), the translation units ``compile_files``, the handle ``lib``,
    and ``struct_names`` (ctypes class -> the C name of the struct it mirrors). What the C
    exporter (:mod:`blocks.codegen.export_c`) copies of a native kernel's library."""

    name: str
    sources: dict
    compile_files: tuple
    lib: ctypes.CDLL
    struct_names: dict


#: every library host_library loaded in this process, in the order they loaded
_LOADED: list[LibrarySource] = []


def library_of_symbol(symbol: str, address: int) -> LibrarySource | None:
    """The loaded library whose C function ``symbol`` is at ``address``, or None (a function
    of a library not loaded through :func:`host_library`)."""
    for found in list(_LOADED):
        fn = getattr(found.lib, symbol, None) if symbol else None
        if fn is not None and ctypes.cast(fn, ctypes.c_void_p).value == address:
            return found
    return None


@cached_once  # threads that start at once (a sweep's chunks) build and load it once, not each
def _host_library(name: str, sources: tuple, compile_files: tuple, mirrors: tuple, declare,
                  setting: tuple):
    """The library, or the BuildError that stopped it (``setting``: $CC and $BLOCKS_CACHE)."""
    try:
        lib = load_library(build_library(name, with_layout_tables(dict(sources), mirrors),
                                         list(compile_files)))
        check_layout(lib, mirrors)
        if declare is not None:
            declare(lib)
        _LOADED.append(LibrarySource(name, dict(sources), tuple(compile_files), lib,
                                     {cls: c_name for _, structs in mirrors for c_name, cls in structs}))
        return lib
    except BuildError as exc:
        return exc
    except LayoutMismatch as exc:
        return BuildError(f"the compiled library {name}: {exc}")
    except AttributeError as exc:  # ctypes: "<path>: undefined symbol: <name>"
        return BuildError(f"the compiled library {name} lacks an entry point: {exc}")


_noticed: set[str] = set()
_notice_lock = threading.Lock()  # chunks on threads may all find a library missing at once


def fallback_notice(what: str, instead: str, exc: BuildError | str) -> None:
    """``blocks: <what> unavailable, <instead> (<why>)`` on stderr in one line, once per
    process for each ``what``: a run without a library goes on, but not silently."""
    _notice_once(what, f"blocks: {what} unavailable, {instead} ({exc})")


def _notice_once(key: str, line: str) -> None:
    """``line`` on stderr, once per process for each ``key``."""
    with _notice_lock:
        if key in _noticed:
            return
        _noticed.add(key)
    print(line, file=sys.stderr)
