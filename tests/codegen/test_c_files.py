"""Every C source of blocks is a real file of the package: each .c under src/blocks compiles
with ``-Wall -Wextra -Werror`` as it is built (the engine's and the kernels' libraries, the
FMUs, the generated headers included), a library's cache key follows every file it is built
from, and a non-editable install ships them all (package data)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import blocks
from blocks.codegen import build, hybrid, native_kernels, runner
from blocks.codegen.build import CFLAGS, compiler

PACKAGE = Path(blocks.__file__).resolve().parent
REPO = PACKAGE.parents[1]
C_FILES = sorted(p.relative_to(PACKAGE).as_posix() for p in PACKAGE.rglob("*.c"))
C_SOURCES = sorted(p.relative_to(PACKAGE).as_posix() for p in PACKAGE.rglob("*") if p.suffix in (".c", ".h"))

#: the compiler's flags for an object file: the libraries' CFLAGS (C99, IEEE arithmetic,
#: -Wall -Wextra -Werror) without those of a shared library, and ISO C's pedantic warnings,
#: which `fmpy compile` turns on for an FMU's sources (tests/fmu)
OBJECT_FLAGS = [f for f in CFLAGS if f not in ("-shared", "-fPIC")] + ["-Wpedantic"]

#: the engine-side libraries (the study's engine, the toolkit's others)
LIBRARIES = [pytest.param("engine", marks=pytest.mark.study), "runner", "kernels", "hybrid",
             "probe"]


def library(name: str) -> tuple[dict[str, str], list[str]]:
    """The sources ({file: text}) of the engine-side library ``name`` and the files compiled."""
    if name == "engine":
        from blocks.jung_hsia.compiled import batch

        return batch.engine_sources(), batch.ENGINE_FILES
    return {"runner": ({"blocks_runner.c": runner._RUNNER_C}, ["blocks_runner.c"]),
            "kernels": ({"blocks_native_kernels.c": native_kernels._KERNELS_C}, ["blocks_native_kernels.c"]),
            "hybrid": ({"blocks_hybrid.c": hybrid._HYBRID_C}, ["blocks_hybrid.c"]),
            "probe": ({build._IEEE_PROBE_FILE: build._IEEE_PROBE_C}, [build._IEEE_PROBE_FILE])}[name]


def _cc() -> list[str]:
    cc = compiler()
    if shutil.which(cc[0]) is None:
        pytest.skip(f"no C compiler '{cc[0]}' on PATH (CI has gcc): the C files are not compiled here")
    return cc


def _real(name: str) -> str:
    """Package path of the real file a library's source ``name`` is (generated ones have none)."""
    found = [f for f in C_SOURCES if f.rsplit("/", 1)[-1] == name]
    return found[0] if len(found) == 1 else f"(generated) {name}"


def test_the_strict_flags_are_the_build_flags():
    assert {"-std=c99", "-Wall", "-Wextra", "-Werror"} <= set(OBJECT_FLAGS)


@pytest.mark.parametrize("name", LIBRARIES)
def test_a_library_s_files_compile_with_every_warning_an_error(tmp_path, name):
    cc = _cc()
    sources, compile_files = library(name)
    for fname, text in sources.items():
        (tmp_path / fname).write_text(text)
        real = PACKAGE / _real(fname)
        if real.exists():  # a real file is compiled as it is, not a copy that drifted
            assert text == real.read_text(), fname
    for fname in compile_files:
        proc = subprocess.run([*cc, *OBJECT_FLAGS, "-c", fname, "-o", f"{fname}.o"], cwd=tmp_path,
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, f"{fname}:\n{proc.stderr}"


@pytest.mark.study  # the study's plant FMU, with an LTI one
@pytest.mark.parametrize("fmi_version", [2, 3])
def test_the_fmus_c_compiles_with_every_warning_an_error_and_ships_as_is(tmp_path, fmi_version):
    """build_fmu compiles with CFLAGS (-Werror): the plant's and an LTI system's sources,
    and its sources/ folder holds each real file the build includes, unchanged."""
    _cc()
    import control

    from blocks.fmu.lti import export_lti_fmu
    from blocks.jung_hsia.plant_fmu import export_plant_fmu
    plant = export_plant_fmu(tmp_path / "plant.fmu", fmi_version=fmi_version)
    lti = export_lti_fmu(control.ss([[0.9, 0.1], [0.0, 0.8]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]], 0.1),
                         tmp_path / "lti.fmu", fmi_version=fmi_version)
    expected = {plant: {"model.c": "jung_hsia/compiled/plant_model.c",
                        "puma_dynamics.c": "jung_hsia/compiled/puma_dynamics.c",
                        "puma_lanes.h": "jung_hsia/compiled/puma_lanes.h",
                        "puma_trig.h": "jung_hsia/compiled/puma_trig.h",
                        "puma_dynamics.h": "jung_hsia/compiled/puma_dynamics.h"},
                lti: {"model.c": "codegen/lti_model.c"}}
    for fmu, files in expected.items():
        with zipfile.ZipFile(fmu) as z:
            shipped = {n[len("sources/"):] for n in z.namelist() if n.startswith("sources/")}
            assert f"fmi{fmi_version}.c" in shipped and "fmu_core.h" in shipped
            for name, real in files.items():
                assert z.read(f"sources/{name}").decode() == (PACKAGE / real).read_text(), (fmu.name, name)
    assert {"puma_tables.h", "puma_terms.h"} <= {n[len("sources/"):] for n in zipfile.ZipFile(plant).namelist()}
    assert "lti_data.h" in {n[len("sources/"):] for n in zipfile.ZipFile(lti).namelist()}


@pytest.mark.study  # the package's C files include the study's
def test_every_c_file_of_the_package_is_compiled_by_a_test_here():
    """The tests above reach every .c under src/blocks: a new file must be added to them."""
    covered = {_real(f) for name in ("engine", "runner", "kernels", "hybrid", "probe")
               for f in library(name)[1]}
    covered |= {"fmu/templates/fmi2.c", "fmu/templates/fmi3.c", "jung_hsia/compiled/plant_model.c",
                "codegen/lti_model.c", "jung_hsia/compiled/puma_dynamics.c"}
    assert set(C_FILES) == covered


@pytest.mark.study  # the study's engine: the library of many files
def test_the_cache_key_follows_every_file_a_library_is_built_from():
    """Editing any one of the engine's files (a header included) gives another library file."""
    sources, files = library("engine")
    cc, flags = ["gcc"], CFLAGS
    before = build._target("engine", sources, files, cc, flags, ())
    for name in sources:
        edited = {**sources, name: sources[name] + "\n/* edited */\n"}
        assert build._target("engine", edited, files, cc, flags, ()) != before, name
    assert set(sources) >= {"puma_lanes.h", "puma_trig.h", "puma_friction.h", "puma_solve3.h",
                            "puma_terms.h", "puma_tables.h", "nn_lanes.h"}


@pytest.mark.study  # the package's C files include the study's
def test_a_non_editable_install_ships_every_c_file(tmp_path):
    """setuptools' build_py (what a wheel holds) with pyproject's package data: every .c and
    .h of the package is there, importlib.resources lists them, and the engine's sources read."""
    if not (REPO / "pyproject.toml").exists():
        pytest.skip(f"not run from a source tree ({REPO} has no pyproject.toml)")
    tree, out = tmp_path / "tree", tmp_path / "lib"
    # a clean copy: setuptools would also take files an earlier build's egg-info lists
    shutil.copytree(REPO / "src", tree / "src",
                    ignore=shutil.ignore_patterns("*.egg-info", "__pycache__"))
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(REPO / name, tree / name)
    proc = subprocess.run([sys.executable, "-c", "import setuptools; setuptools.setup()", "-q",
                           "build_py", "--build-lib", str(out)], cwd=tree, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    listing = subprocess.run(
        [sys.executable, "-c",
         "import importlib.resources as r, blocks\n"
         "def walk(t, at=''):\n"
         "    for c in t.iterdir():\n"
         "        name = at + c.name\n"
         "        if c.is_dir(): yield from walk(c, name + '/')\n"
         "        elif c.name.endswith(('.c', '.h')): yield name\n"
         "print('\\n'.join(sorted(walk(r.files('blocks')))))\n"
         "from blocks.jung_hsia.compiled.batch import engine_sources\n"
         "assert engine_sources() and blocks.__file__.startswith(" + repr(str(out)) + ")\n"],
        env={**os.environ, "PYTHONPATH": str(out)}, cwd=tmp_path, capture_output=True, text=True,
        timeout=300)
    assert listing.returncode == 0, listing.stderr
    assert listing.stdout.split() == C_SOURCES
