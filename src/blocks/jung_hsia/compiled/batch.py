"""Batched C entry points of the compiled engine: one call runs every batch row of a block.

The plant and the computed-torque law, and the wrist-centre forward kinematics (a second
implementation of ``blocks.jung_hsia.robot.kinematics.wrist_position``, checked against it).

They add no dynamics of their own: the plant and CT run rows ``LANES`` at a time through
``puma_lanes.h`` (the code ``puma_dynamics.c`` runs with one lane, here with ``LANES`` in
lockstep, which the compiler vectorizes; the same bits as one row alone), and the remaining
rows through ``puma_dynamics.c``'s one-row functions for a model merged once
(``puma_plant_step_merged``, ``puma_terms_merged``; a job holds each model merged when the
engine sets it up, lane by lane for the lockstep groups and as it is for the lone rows).  The C is ``puma_batch.c``,
``puma_wrist.c`` and the NN's ``nn_batch.c`` (:mod:`blocks.jung_hsia.compiled.nn`), next to this module.  Every array argument is a
pointer to row 0 and a row step in doubles, so the engine hands the simulator's (batch,
width) arena views to C without copying.  Models come as a table of the distinct ones and an
index per row (NULL: one model for all rows), gains with a row step (0: one for all rows), so
payload, friction and gains may differ per row.  A job struct holds all of it, so a tick
costs one foreign call with one argument.  The structs' ctypes mirrors are in
:mod:`blocks.jung_hsia.compiled.engine`; the two are compared field by field when the library loads
(:mod:`blocks.codegen.layout`).
"""
from __future__ import annotations

import functools

from blocks.codegen.csource import c_define, c_file
from .puma import puma_sources

__all__ = ["engine_sources", "ENGINE_FILES", "ENGINE_HEADERS"]

#: rows evaluated in lockstep: eight, two AVX2 vectors of four where the library is built for
#: such a CPU (-march=native).  Measured on this shared 2-core AMD EPYC (Zen 3), CPU seconds
#: for three 250-row Scheme B chunks, four and eight lanes alternating in 18 pairs: eight took
#: less in 17, median 1.47 against 1.64 s (sixteen lanes: 1.48-1.54 s).  Built portably
#: (SSE2) eight and four were alike (a standalone C harness, 250 rows: four 1.83-1.94, eight
#: 1.85-1.95 µs per row and sample).
#: The last rows of a batch fill a group with repeats of the last row when they are at
#: least four (lockstep_rows), else go one by one (the one-row C; the same bits either way).
#: (puma_batch.c's PUMA_LANES, read from there)
LANES = c_define(c_file("puma_batch.c", __package__), "PUMA_LANES")

#: the files compiled into the engine's library
ENGINE_FILES = ["puma_dynamics.c", "puma_batch.c", "puma_wrist.c", "nn_batch.c"]
#: the headers of its own they include (puma_dynamics.c's come with puma_sources): the NN's
#: outputs, which nn_batch.c includes for one lane and for its lockstep lanes
ENGINE_HEADERS = ["nn_lanes.h"]


def engine_sources() -> dict[str, str]:
    """All C of the compiled engine, ``{file name: text}``: the contract files,
    ``puma_batch.c``, ``puma_wrist.c`` and the NN prefilter's ``nn_batch.c`` with its
    ``nn_lanes.h``."""
    return dict(_engine_sources())


@functools.lru_cache(maxsize=1)
def _engine_sources() -> dict[str, str]:
    # read once: the engine asks for them at every kernel it binds
    return {**puma_sources(),
            **{name: c_file(name, __package__) for name in ENGINE_FILES[1:] + ENGINE_HEADERS}}
