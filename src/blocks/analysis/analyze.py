"""`blocks analyze`: every section that applies to a diagram, as numbers (no files, no plots).

:func:`analyze` returns a dict with ``linearised`` (the one-step map, any diagram) and the
entries of every registered section that applies (:mod:`.sections`: packages add their own,
e.g. the Jung & Hsia study's error dynamics, arm loop and η edge), plus the arrays the figures
need under ``_plot`` (left out of analysis.json). A diagram with per-row parameters (say the CT
gains K_P, K_D, one per batch row) is a batch of configurations: :func:`analyze_rows` gives one
analysis per row, as python-control gives a list for a list of systems.
"""
from __future__ import annotations

import sys

import numpy as np

from ..core.diagram import Diagram
from ..core.settings import seeds_per_row
from . import points
from .export import OneStepMap, block_params, diagram_seed, is_flag, rebuilt
from .linearize import central_jacobian, complex_pairs, linearize, operating_point, spectrum
from .sections import RESERVED, AnalysisContext, applicable


def section_linearised(diagram: Diagram, at: float, seed: int) -> dict:
    """The toolkit's own section, for any diagram with state: ``control.linearize`` of the
    one-step map about the scheduler's state at ``at`` (s), its eigenvalues, spectral radius and
    verdict, checked against central differences of the scheduler's tick. A multirate diagram
    has no such map (its held outputs are hidden states): the section is then only
    ``left_out``, the reason, and the analysis points lift the diagram to its rate period."""
    if diagram.rate_period > 1:
        return {"left_out": f"the one-step map is exported for single-rate diagrams only; this "
                            f"one's blocks run every {diagram.rate_period} ticks between them "
                            f"(--loop and --io lift it to its rate period, "
                            f"{diagram.T * diagram.rate_period:g} s)"}
    op = operating_point(diagram, at, seed=seed)
    lin = linearize(diagram, op, seed=seed)
    spec = spectrum(lin)
    # python-control's forward differences against our central ones: where they disagree the
    # map has a kink or jump here (friction's sgn at q̇ = 0, a 0/1 flag), not a derivative
    n = lin.nstates
    J = central_jacobian(OneStepMap(diagram, seed=seed, batch=2 * n), op.k, op.x[None],
                         op.u[None] if op.u.size else None)[0]
    smooth = np.array([not is_flag(s.split("[")[0]) for s in lin.state_labels])
    gap = np.abs(lin.A - J) / np.maximum(1.0, np.abs(J))
    mismatch = float(gap[:, smooth].max()) if smooth.any() else 0.0
    worst = lin.state_labels[int(np.argmax(gap[:, smooth].max(axis=0)))] if smooth.any() else None
    return {"t": op.t, "n_states": int(n), "eigenvalues": complex_pairs(spec["eigenvalues"]),
            "spectral_radius": spec["spectral_radius"], "verdict": spec["verdict"],
            "stable": spec["verdict"] == "stable",
            "central_difference_mismatch": mismatch, "differentiable": mismatch < 1e-3,
            "least_smooth_state": worst,
            "_plot": {"eigenvalues": spec["eigenvalues"]}}


def per_row_parameters(diagram: Diagram) -> list[tuple[str, str]]:
    """(block, parameter) of every parameter given one value per batch row."""
    return [(b, p) for b, blk in diagram.blocks.items() for p in blk.per_row_params()]


def has_rows(diagram: Diagram) -> bool:
    """Whether the diagram's batch rows are different configurations (per-row parameters or
    different seeds), which :func:`analyze_rows` analyses one by one."""
    seed = diagram.seed
    return bool(per_row_parameters(diagram)) or (isinstance(seed, (list, tuple))
                                                 and len(set(seed)) > 1)


def row_diagrams(diagram: Diagram) -> list[tuple[Diagram, int]]:
    """Each batch row's configuration alone, with its seed: the diagram at batch 1 with every
    per-row parameter at that row's value. A per-row count that is not the diagram's batch is
    a DiagramError naming block and parameter."""
    for blk in diagram.blocks.values():
        blk.check_batch(diagram.batch)
    seeds = seeds_per_row(diagram.seed, diagram.batch)
    rows = []
    for i, seed in enumerate(seeds):
        replace = {b: type(blk)(**block_params(blk, **{p: v[i] for p, v in per_row.items()}))
                   for b, blk in diagram.blocks.items() if (per_row := blk.per_row_params())}
        rows.append((rebuilt(diagram, replace, batch=1, seed=seed), seed))
    return rows


def analyze_rows(diagram: Diagram, *, at: float = 0.0, measure: bool = True,
                 log=sys.stderr, loop: str | None = None, io=()) -> list[dict]:
    """:func:`analyze` of every batch row's configuration alone (:func:`row_diagrams`), each
    with its row's seed; each result also has ``row`` (its index) and ``per_row`` ('block.param'
    -> that row's value)."""
    values = {f"{b}.{p}": getattr(diagram.blocks[b], p) for b, p in per_row_parameters(diagram)}
    results = []
    for i, (row, seed) in enumerate(row_diagrams(diagram)):
        print(f"row {i} of {diagram.batch}", file=log, flush=True)
        result = analyze(row, at=at, seed=seed, measure=measure, log=log, loop=loop, io=io)
        result["row"] = i
        result["per_row"] = {k: np.asarray(v[i]).tolist() for k, v in values.items()}
        results.append(result)
    return results


def analyze(diagram: Diagram, *, at: float = 0.0, seed: int | None = None, measure: bool = True,
            log=sys.stderr, loop: str | None = None, io=()) -> dict:
    """All sections that apply to ``diagram``, about time ``at`` (s) of its run: ``linearised``
    (:func:`section_linearised`), ``loop`` at the signal ``loop`` (margins, crossovers, closed-loop
    poles: :func:`blocks.analysis.points.loop_analysis`) and ``io``, one entry per (input,
    output) pair of signals in ``io`` (:func:`blocks.analysis.points.io_analysis`) where asked,
    then each registered section that applies (:func:`blocks.analysis.sections.applicable`), in
    registration order (for a multirate diagram they are ``left_out_sections``, with the reason:
    they build on the one-step map, which it has not). A diagram with per-row parameters is a DiagramError naming the first:
    :func:`analyze_rows` analyses it row by row."""
    found = per_row_parameters(diagram)
    if found:
        b, p = found[0]
        raise diagram.blocks[b].param_error(
            p, "is given per batch row, and analyze() takes one configuration; analyze_rows() "
               "analyses each row's (as blocks analyze does)")
    seed = diagram_seed(diagram, seed)
    result: dict = {"diagram": diagram.name, "T": diagram.T, "seed": seed, "at": float(at)}
    result["linearised"] = section_linearised(diagram, at, seed)
    if loop is not None:
        result["loop"] = points.loop_analysis(diagram, loop, at=at, seed=seed)
    if io:
        result["io"] = points.io_analysis(diagram, io, at=at, seed=seed)
    if "left_out" in result["linearised"]:
        # the registered sections build on the one-step map about the operating point, which
        # a multirate diagram does not have: they are left out for the same reason
        result["left_out_sections"] = {section.name: result["linearised"]["left_out"]
                                       for section in applicable(diagram)}
        return result
    for section in applicable(diagram):
        entries = section.compute(diagram, AnalysisContext(float(at), seed, measure, log, result))
        if not isinstance(entries, dict) or section.name not in entries:
            raise TypeError(f"section '{section.name}' ({section.module}): compute() must return "
                            f"a dict with an entry '{section.name}', got {type(entries).__name__}")
        taken = [k for k in entries if k in result or k in RESERVED]
        if taken:
            raise TypeError(f"section '{section.name}' ({section.module}) returns '{taken[0]}', "
                            "which the analysis has already")
        result.update(entries)
    return result


def numbers_only(result: dict) -> dict:
    """The result without the plotting arrays (keys starting with '_'), for analysis.json."""
    if isinstance(result, dict):
        return {k: numbers_only(v) for k, v in result.items() if not str(k).startswith("_")}
    if isinstance(result, (list, tuple)):
        return [numbers_only(v) for v in result]
    if isinstance(result, np.generic):
        return result.item()
    if isinstance(result, float) and not np.isfinite(result):
        return None if np.isnan(result) else ("inf" if result > 0 else "-inf")
    return result


__all__ = ["analyze", "analyze_rows", "row_diagrams", "per_row_parameters", "has_rows", "numbers_only",
           "section_linearised"]
