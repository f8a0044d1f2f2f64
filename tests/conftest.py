"""Shared fixtures, and the toolkit's tests without the study: ``BLOCKS_WITHOUT_STUDY=1 python3 -m pytest -q``.

The Jung & Hsia study (``blocks.jung_hsia``) is a plugin of the toolkit, which must work without
it. A test needs the study, and carries the ``study`` mark, when

- it lives under ``tests/jung_hsia`` (the study's own tests), or
- it is marked so: ``@pytest.mark.study``, a module's ``pytestmark = pytest.mark.study`` or a
  parameter's ``pytest.param(..., marks=pytest.mark.study)``, or
- it uses the ``study`` fixture, directly or through the fixtures it uses (a fixture that needs
  the study asks for ``study``: tests/fmu/conftest.py's ``plant_fmus``).

Nothing else is guessed. With ``BLOCKS_WITHOUT_STUDY=1`` those tests are deselected and the study
cannot be imported, in this process nor in the Python processes the tests start
(tests/without_study/ goes first on their PYTHONPATH), as if its folder were deleted: its entry
point then fails to load, which the toolkit reports and survives. So a toolkit test that needs
the study without saying so fails in that run rather than passing by luck, and a toolkit test
module that imports the study at its top is a collection error there (a module with some
study tests imports the study inside them). tests/test_study_marks.py checks, in the normal run,
that the other run collects without error exactly the tests not marked; ``.ci/run`` runs the
suite both ways.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

WITHOUT_STUDY = os.environ.get("BLOCKS_WITHOUT_STUDY") == "1"
_HERE = Path(__file__).resolve().parent
_STUDY_TESTS = _HERE / "jung_hsia"
_WITHOUT_STUDY_PATH = _HERE / "without_study"  # study_absent.py, and the sitecustomize.py that runs it

if WITHOUT_STUDY:
    sys.path.insert(0, str(_WITHOUT_STUDY_PATH))
    import study_absent

    study_absent.keep_the_study_out()
    os.environ["PYTHONPATH"] = os.pathsep.join(
        [str(_WITHOUT_STUDY_PATH)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])


def needs_study(item) -> bool:
    """Whether a collected test needs the study (see the module docstring)."""
    path = Path(str(item.fspath)).resolve()
    return (_STUDY_TESTS in path.parents or item.get_closest_marker("study") is not None
            or "study" in getattr(item, "fixturenames", ()))


def pytest_configure(config):
    config.addinivalue_line("markers", "study: the test needs the Jung & Hsia study (blocks.jung_hsia)")


def pytest_collection_modifyitems(config, items):
    keep, dropped = [], []
    for item in items:
        if needs_study(item):
            item.add_marker(pytest.mark.study)
            (dropped if WITHOUT_STUDY else keep).append(item)
        else:
            keep.append(item)
    if dropped:
        config.hook.pytest_deselected(items=dropped)
        items[:] = keep


def pytest_ignore_collect(collection_path, config):
    """Without the study, its own tests are not even imported (they import it at their top)."""
    if WITHOUT_STUDY and (collection_path == _STUDY_TESTS or _STUDY_TESTS in collection_path.parents):
        return True
    return None


@pytest.fixture(scope="session")
def study():
    """The study's package, ``blocks.jung_hsia``. A fixture that needs the study asks for this
    one, which marks every test that uses that fixture ``study`` (see the module docstring)."""
    import blocks.jung_hsia

    return blocks.jung_hsia


#: the shipped diagrams with an FMU block: the block whose ``path`` names a built FMU
FMU_BLOCKS = {"scheme_b_fmu.yaml": "plant", "scheme_b_controller_fmu.yaml": "ctl"}


@pytest.fixture(scope="session")
def shipped_fmu_sets(tmp_path_factory, study) -> dict[str, list[str]]:
    """The overrides that point each shipped FMU diagram's FMU block at an FMU built for this
    session (never committed): diagram file name -> ``[block.path=...]``."""
    import blocks
    from blocks.fmu.diagram import export_diagram_fmu
    from blocks.jung_hsia.plant_fmu import export_plant_fmu

    folder = tmp_path_factory.mktemp("shipped_fmus")
    diagrams = Path(__file__).resolve().parents[1] / "diagrams"
    built = {"scheme_b_fmu.yaml": export_plant_fmu(folder / "PumaPlant.fmu", fmi_version=2),
             "scheme_b_controller_fmu.yaml": export_diagram_fmu(
                 blocks.load_diagram(diagrams / "scheme_b_controller.yaml"),
                 folder / "scheme_b_controller.fmu")}
    return {name: [f"{FMU_BLOCKS[name]}.path={path}"] for name, path in built.items()}


_PROBE = ("import sys; from blocks.cli import _parser; _parser(['--help']); "
          "print(' '.join(m for m in sys.modules if m.startswith('blocks')))")


@pytest.fixture(scope="session")
def modules_blocks_help_imports() -> set[str]:
    """The blocks.* modules a fresh process has imported once it built `blocks --help`'s parser
    (what every command pays at start-up, before it does anything)."""
    proc = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return set(proc.stdout.split())


@pytest.fixture(scope="session")
def documentation() -> str:
    """The README and every Markdown page under docs/, as one text: what a test reads to check
    that a number the documentation states is the one the run gives."""
    root = Path(__file__).resolve().parents[1]
    pages = [root / "README.md", *sorted((root / "docs").rglob("*.md"))]
    return "\n".join(page.read_text() for page in pages)
