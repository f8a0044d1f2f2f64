"""FMU export (FMI 2.0 / 3.0 co-simulation, compiled C) and the FMU block that runs any
co-simulation FMU inside a diagram.

>>> from blocks.fmu import export_lti_fmu    # doctest: +SKIP
>>> export_lti_fmu(control.ss(0.9, 1, 1, 0, 0.01), "lti.fmu", fmi_version=2)   # doctest: +SKIP

The names below are imported when first used: the export's model description, build and
zip code is not loaded by the FMU block, or by `blocks` building its parser.
"""
from __future__ import annotations

import importlib

_WHERE = {"FMUBuildError": "build", "FMUModel": "export", "build_fmu": "export",
          "export_lti_fmu": "lti", "lti_model": "lti"}

__all__ = ["FMUBuildError", "FMUModel", "build_fmu", "export_lti_fmu", "lti_model"]


def __getattr__(name: str):
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
