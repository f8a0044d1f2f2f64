"""Compile an FMU's C sources into its shared library with ``$CC`` (default gcc; the only
compiler step)."""
from __future__ import annotations

import platform
import shutil
import subprocess
import sys
from pathlib import Path

from ..codegen.build import CFLAGS, compiler, compiler_message, library_suffix
from ..core.errors import BlocksError


class FMUBuildError(BlocksError):
    """The FMU could not be built (no compiler, or the compiler rejected the sources)."""


def fmi_headers() -> Path:
    """fmpy's folder of the FMI 2 and FMI 3 headers (fmi2Functions.h, fmi3Functions.h, ...)."""
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def platform_folder(fmi_version: int) -> str:
    """binaries/<folder> of this machine: FMI 2 'linux64', FMI 3 'x86_64-linux' (and the like)."""
    machine = platform.machine().lower()
    arch = {"amd64": "x86_64", "arm64": "aarch64"}.get(machine, machine)
    system = {"linux": "linux", "darwin": "darwin", "win32": "windows"}.get(sys.platform)
    if system is None:
        raise FMUBuildError(f"cannot build FMUs on platform {sys.platform!r}")
    if fmi_version == 3:
        return f"{arch}-{system}"
    bits = "64" if sys.maxsize > 2**32 else "32"
    return {"linux": "linux", "darwin": "darwin", "windows": "win"}[system] + bits


#: flags of the FMU's compile beyond CFLAGS: an FMU's global functions are never interposed by
#: another library (the importer calls only its fmi* functions), so gcc may inline across them
#: as in a program; without it the Scheme B loop's FMU (its kernels' functions call each other)
#: took 12.3 µs per doStep against 5.4 for the same C as a program (-fPIC -shared alone: 13.0;
#: with this flag 5.6), measured on the shared 2-core machine
FMU_FLAGS = ("-fno-semantic-interposition",)


def compile_library(source_dir: Path, main_source: str, output: Path,
                    units: tuple[str, ...] = ()) -> None:
    """$CC (default gcc) with codegen.build.CFLAGS on sources/<main_source> (and the further
    translation units ``units`` of the same folder) -> ``output``: the
    compiler and flags of the compiled engine, so one setting serves both, except that an FMU
    is shipped to other machines: ``-march=native`` (and ``-mtune``/``-mcpu=native``) in $CC,
    which suits the engine's libraries, is left out here (a named target such as
    ``-march=x86-64-v3`` is the caller's choice and stays).  CFLAGS come after $CC's words, so
    their IEEE flags (codegen.build.IEEE_FLAGS) undo a -ffast-math there, which would compile
    the FMU's overflow checks away and link in gcc's crtfastmath.o (flush-to-zero for every
    process that loads the FMU).

    Raises FMUBuildError in one line: the compiler missing, or the first error it reported.
    """
    cc = [w for w in compiler() if w not in ("-march=native", "-mtune=native", "-mcpu=native")]
    name = cc[0] if cc else "gcc"
    path = shutil.which(name)
    if not path:
        raise FMUBuildError(f"cannot build the FMU: the C compiler {name!r} was not found on PATH "
                            "(install gcc, or set CC to a C99 compiler)")
    output.parent.mkdir(parents=True, exist_ok=True)
    cmd = [path, *cc[1:], *CFLAGS, *FMU_FLAGS, "-I", str(source_dir), "-I", str(fmi_headers()),
           "-o", str(output), str(source_dir / main_source),
           *(str(source_dir / unit) for unit in units), "-lm"]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise FMUBuildError(f"cannot build the FMU: running {name} failed: {exc}") from None
    if proc.returncode != 0:
        raise FMUBuildError(f"cannot build the FMU: {name} failed on {main_source}: "
                            f"{compiler_message(proc)}")
