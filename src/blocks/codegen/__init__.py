"""One source of truth for the robot dynamics in C, shared by the FMU and the compiled engine.

:func:`puma_sources` generates ``puma_dynamics.h`` and ``puma_dynamics.c`` from
``blocks.robot``'s model (contract: :mod:`blocks.codegen.puma`); :mod:`blocks.codegen.build`
compiles C into a cache folder and loads it with ctypes.
"""
from __future__ import annotations

from .puma import puma_sources

__all__ = ["puma_sources"]
