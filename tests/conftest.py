"""Shared fixtures, and the toolkit's tests without the study: ``BLOCKS_WITHOUT_STUDY=1 python3 -m pytest -q``.

The Jung & Hsia study (``blocks.jung_hsia``) is a plugin of the toolkit, which must work without
it. With ``BLOCKS_WITHOUT_STUDY=1`` the study cannot be imported (as if its folder were deleted:
its entry point then fails to load, which the toolkit reports and survives), and the tests that
use it are deselected: those under ``tests/jung_hsia`` and every other test whose code names
the study, its blocks or its diagrams (the words in ``STUDY_WORDS``). A toolkit test that needs
the study without naming it fails in that run rather than passing by luck. ``.ci/run`` runs the
suite both ways.
"""
from __future__ import annotations

import importlib.abc
import inspect
import os
import subprocess
import sys
from pathlib import Path

import pytest

WITHOUT_STUDY = os.environ.get("BLOCKS_WITHOUT_STUDY") == "1"
STUDY = "blocks.jung_hsia"
#: what a test's code says when it uses the study: its package, its block types, its diagrams
STUDY_WORDS = ("jung_hsia", "PumaPlant", "ComputedTorque", "NNPrefilter", "Trajectory",
               "WristPosition", "scheme_", "ct_only", "composite_", "reproduce", "PAPER",
               "plant_fmu", "native_plant_run")
_HERE = Path(__file__).resolve().parent


class _StudyAbsent(importlib.abc.MetaPathFinder):
    """Refuses ``blocks.jung_hsia`` and its modules, as a deleted folder would."""

    def find_spec(self, name, path=None, target=None):
        if name == STUDY or name.startswith(STUDY + "."):
            raise ModuleNotFoundError(f"No module named '{name}' (BLOCKS_WITHOUT_STUDY=1)", name=name)
        return None


if WITHOUT_STUDY:
    if any(m == STUDY or m.startswith(STUDY + ".") for m in sys.modules):
        raise RuntimeError("the study was imported before the tests' conftest could keep it out")
    sys.meta_path.insert(0, _StudyAbsent())


def uses_study(item) -> bool:
    """Whether a collected test needs the study (see the module docstring)."""
    path = Path(str(item.fspath)).resolve()
    if _HERE / "jung_hsia" in path.parents:
        return True
    function = getattr(item, "function", None)
    try:
        source = inspect.getsource(function) if function is not None else ""
    except (OSError, TypeError):
        source = ""
    params = repr(getattr(getattr(item, "callspec", None), "params", ""))
    return any(word in source or word in params for word in STUDY_WORDS)


def pytest_configure(config):
    config.addinivalue_line("markers", "study: the test needs the Jung & Hsia study (blocks.jung_hsia)")


def pytest_collection_modifyitems(config, items):
    keep, dropped = [], []
    for item in items:
        if uses_study(item):
            item.add_marker(pytest.mark.study)
            (dropped if WITHOUT_STUDY else keep).append(item)
        else:
            keep.append(item)
    if dropped:
        config.hook.pytest_deselected(items=dropped)
        items[:] = keep


def pytest_ignore_collect(collection_path, config):
    """Without the study, its test folder is not even imported, nor a test module that imports
    the study at its top (its tests use it)."""
    if not WITHOUT_STUDY:
        return None
    if collection_path == _HERE / "jung_hsia" or _HERE / "jung_hsia" in collection_path.parents:
        return True
    if collection_path.suffix == ".py" and collection_path.is_file():
        top = [line for line in collection_path.read_text().splitlines()
               if line.startswith(("from ", "import "))]
        if any(STUDY in line for line in top):
            return True
    return None


_PROBE = ("import sys; from blocks.cli import _parser; _parser(['--help']); "
          "print(' '.join(m for m in sys.modules if m.startswith('blocks')))")


@pytest.fixture(scope="session")
def modules_blocks_help_imports() -> set[str]:
    """The blocks.* modules a fresh process has imported once it built `blocks --help`'s parser
    (what every command pays at start-up, before it does anything)."""
    proc = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return set(proc.stdout.split())
