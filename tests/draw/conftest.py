"""Fixtures shared by the drawing tests."""
from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def plant_fmu(tmp_path_factory, study):
    """diagrams/scheme_b_fmu.yaml names a built FMU; build one (never committed), once."""
    from blocks.jung_hsia.plant_fmu import export_plant_fmu

    return export_plant_fmu(tmp_path_factory.mktemp("fmu") / "PumaPlant.fmu")
