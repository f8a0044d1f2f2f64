"""C code generated from the robot model (one source of truth for the compiled engine and the FMU).

Work in progress: :func:`puma_sources` will return the generated ``puma_dynamics.h`` and
``puma_dynamics.c`` (see the contract in the module :mod:`blocks.codegen.puma`).
"""

from __future__ import annotations

__all__ = ["puma_sources"]


def puma_sources() -> dict:
    """{"puma_dynamics.h": ..., "puma_dynamics.c": ...} generated from blocks.robot (not yet)."""
    raise NotImplementedError("blocks.codegen.puma_sources is being written on branch codegen")
