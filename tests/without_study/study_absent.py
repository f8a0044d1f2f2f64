"""The Jung & Hsia study made unimportable, as if its folder were deleted (for
``BLOCKS_WITHOUT_STUDY=1``, see tests/conftest.py)."""
from __future__ import annotations

import importlib.abc
import sys

STUDY = "blocks.jung_hsia"


class StudyAbsent(importlib.abc.MetaPathFinder):
    """Refuses ``blocks.jung_hsia`` and its modules, as a deleted folder would (the installed
    plugin's entry point then fails to load, which the toolkit reports and survives)."""

    def find_spec(self, name, path=None, target=None):
        if name == STUDY or name.startswith(STUDY + "."):
            raise ModuleNotFoundError(f"No module named '{name}' (BLOCKS_WITHOUT_STUDY=1)", name=name)
        return None


def keep_the_study_out() -> None:
    """From now on no import in this process finds the study; it must not have been imported."""
    imported = sorted(m for m in sys.modules if m == STUDY or m.startswith(STUDY + "."))
    if imported:
        raise RuntimeError(f"the study was imported before it could be kept out: {', '.join(imported)}")
    if not any(isinstance(finder, StudyAbsent) for finder in sys.meta_path):
        sys.meta_path.insert(0, StudyAbsent())
