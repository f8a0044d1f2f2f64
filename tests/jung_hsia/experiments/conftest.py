"""One in-process `blocks reproduce` per test session, shared by every slow test: the headline
numbers, the tables' checks and the CLI test (which then finds every run in the cache)."""
from __future__ import annotations

import io
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def reproduction(tmp_path_factory):
    """(output folder, metrics) of the whole reproduction, computed once."""
    from blocks.jung_hsia.experiments.reproduce import reproduce

    out = tmp_path_factory.mktemp("reproduce")
    metrics = reproduce(out, progress=False, diagrams=ROOT / "diagrams", log=io.StringIO())
    return out, metrics
