"""FMU export (FMI 2.0 / 3.0 co-simulation, compiled C) and the FMU block that runs any
co-simulation FMU inside a diagram.

>>> from blocks.fmu import export_plant_fmu, export_lti_fmu    # doctest: +SKIP
>>> export_plant_fmu("PumaPlant.fmu", fmi_version=2, payload_mass=5.0)   # doctest: +SKIP
"""
from __future__ import annotations

from .build import FMUBuildError
from .export import FMUModel, build_fmu
from .lti import export_lti_fmu, lti_model

__all__ = ["FMUBuildError", "FMUModel", "build_fmu", "export_lti_fmu", "lti_model"]
