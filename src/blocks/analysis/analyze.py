"""`blocks analyze`: every section that applies to a diagram, as numbers (no files, no plots).

:func:`analyze` returns a dict with the sections of issue 6 — ``linearised`` (any diagram),
``error_dynamics``, ``sampled_loop``, ``arm_loop``/``payload`` (diagrams with a computed-torque
loop), ``eta_limit`` (diagrams with an NNPrefilter) — plus the arrays the figures need under
``_plot`` (left out of analysis.json). A diagram with per-row parameters (say the CT gains
K_P, K_D, one per batch row) is a batch of configurations: :func:`analyze_rows` gives one
analysis per row, as python-control gives a list for a list of systems.
"""
from __future__ import annotations

import sys
import time

import numpy as np

from ..core.diagram import Diagram
from ..core.params import positive_vector
from ..core.settings import seeds_per_row
from ..jung_hsia.analysis import arm_loop, error_dynamics, eta_search, learning
from ..jung_hsia.analysis.error_dynamics import complex_pairs
from .export import OneStepMap, block_params, diagram_seed, is_flag, rebuilt
from .linearize import central_jacobian, linearize, operating_point, spectrum

PAYLOAD_MASSES = np.linspace(0.0, 40.0, 9)   # kg
PATH_POINTS = 64                              # ≥ 50 survive the friction screen on our paths


def section_linearised(diagram: Diagram, at: float, seed: int) -> dict:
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


def section_error_dynamics(diagram: Diagram, parts) -> dict:
    ct = diagram.blocks[parts.ct]
    out = error_dynamics.error_dynamics(positive_vector(ct, "K_P", 3), positive_vector(ct, "K_D", 3),
                                        diagram.T)
    out["block"] = parts.ct
    return out


def section_sampled_loop(diagram: Diagram, parts, at: float, seed: int) -> dict:
    ct = diagram.blocks[parts.ct]
    res = arm_loop.hold_effect(diagram, parts, at, positive_vector(ct, "K_P", 3),
                               positive_vector(ct, "K_D", 3), seed=seed)
    rows = res["rows"]
    for r in rows:
        r["_eig"] = r.pop("eigenvalues")
        r["_ideal"] = r.pop("ideal_eigenvalues")
    ratios = [rows[i]["matrix_gap"] / rows[i + 1]["matrix_gap"] for i in range(len(rows) - 1)]
    eig_ratios = [rows[i]["eigenvalue_gap"] / rows[i + 1]["eigenvalue_gap"] for i in range(len(rows) - 1)]
    return {"t": res["t"],
            "T": [r["T"] for r in rows],
            "eigenvalues": [complex_pairs(r["_eig"]) for r in rows],
            "ideal_eigenvalues": [complex_pairs(r["_ideal"]) for r in rows],
            "eigenvalue_gap": [r["eigenvalue_gap"] for r in rows],
            "matrix_gap": [r["matrix_gap"] for r in rows],
            "matrix_gap_per_second": [r["matrix_gap"] / r["T"] for r in rows],
            "matrix_gap_ratio": ratios, "eigenvalue_gap_ratio": eig_ratios,
            "_plot": {"rows": rows}}


def section_arm_loop(diagram: Diagram, parts, seed: int, ideal_z: float) -> tuple[dict, dict]:
    path = arm_loop.along_path(diagram, parts, n_points=PATH_POINTS, seed=seed)
    smooth = ~path["non_smooth"]
    sweep = arm_loop.payload_sweep(diagram, parts, PAYLOAD_MASSES, n_points=PATH_POINTS, seed=seed)
    plant = diagram.blocks[parts.plant]
    arm = {"points": int(len(path["t"])), "smooth_points": int(smooth.sum()),
           "non_smooth_t": [float(t) for t in path["t"][~smooth]],
           "payload_mass": float(plant.payload_mass),
           "max_spectral_radius": path["max_spectral_radius"],
           "min_spectral_radius": float(path["spectral_radius"][smooth].min()),
           "ideal_pole_z": ideal_z,
           "stable_along_path": bool(path["max_spectral_radius"] < 1.0),
           "_plot": {"t": path["t"], "eigenvalues": path["eigenvalues"], "non_smooth": path["non_smooth"]}}
    return arm, sweep


def section_eta_limit(diagram: Diagram, seed: int, measure: bool, log) -> dict | None:
    found = learning.setup_from(diagram, seed)
    if found is None:
        return None
    setup, nn, traj = found
    blk = diagram.blocks[nn]
    diagram_eta = float(np.max(np.atleast_1d(blk.eta)))
    out: dict = {"diagram_eta": diagram_eta, "diagram_gradient": blk.gradient, "alpha": setup.alpha,
                 "hidden": int(blk.hidden), "activation": blk.activation, "phi": setup.phi,
                 "rho": learning.hidden_magnitude(diagram, nn, traj, seed),
                 "K_P": setup.K_P.tolist(), "K_D": setup.K_D.tolist()}
    etas = np.geomspace(1e-6, 10.0, 81)
    curves = {}
    for form in learning.FORMS:
        d, r = learning.directions(float(setup.K_P[0]), float(setup.K_D[0]), form, setup.phi)
        V = np.array([setup.K_P[0], setup.K_D[0], 1.0])[: len(d)]
        entry = {"predicted": learning.predicted_edge(setup, form),
                 "loop_gain_V_d": float(V @ d),
                 "spectral_radius_at_diagram_eta": learning.spectral_radius(setup, diagram_eta, form)}
        curves[form] = [learning.spectral_radius(setup, e, form) for e in etas]
        if measure:
            start = time.perf_counter()
            search = eta_search.measured_edge(diagram, nn, form, entry["predicted"], seed=seed)
            entry.update(measured=search.edge, bracket=list(search.bracket),
                         bisection_steps=search.bisection_steps, runs=search.rounds,
                         monotone=search.monotone(),
                         candidates=[{"eta": c.eta, "diverged_at": c.diverged_at}
                                     for c in sorted(search.candidates, key=lambda c: c.eta)],
                         seconds=round(time.perf_counter() - start, 2))
            print(f"  eta edge ({form}): predicted {entry['predicted']:.4g}, measured "
                  f"{search.edge:.4g} ({search.rounds} batched runs)", file=log, flush=True)
        out[form] = entry
    out["_plot"] = {"etas": etas, "curves": curves}
    return out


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
                 log=sys.stderr) -> list[dict]:
    """:func:`analyze` of every batch row's configuration alone (:func:`row_diagrams`), each
    with its row's seed; each result also has ``row`` (its index) and ``per_row`` ('block.param'
    -> that row's value)."""
    values = {f"{b}.{p}": getattr(diagram.blocks[b], p) for b, p in per_row_parameters(diagram)}
    results = []
    for i, (row, seed) in enumerate(row_diagrams(diagram)):
        print(f"row {i} of {diagram.batch}", file=log, flush=True)
        result = analyze(row, at=at, seed=seed, measure=measure, log=log)
        result["row"] = i
        result["per_row"] = {k: np.asarray(v[i]).tolist() for k, v in values.items()}
        results.append(result)
    return results


def analyze(diagram: Diagram, *, at: float = 0.0, seed: int | None = None, measure: bool = True,
            log=sys.stderr) -> dict:
    """All sections that apply to ``diagram``, about time ``at`` (s) of its run. A diagram
    with per-row parameters is a DiagramError naming the first: :func:`analyze_rows` analyses
    it row by row."""
    found = per_row_parameters(diagram)
    if found:
        b, p = found[0]
        raise diagram.blocks[b].param_error(
            p, "is given per batch row, and analyze() takes one configuration; analyze_rows() "
               "analyses each row's (as blocks analyze does)")
    seed = diagram_seed(diagram, seed)
    result: dict = {"diagram": diagram.name, "T": diagram.T, "seed": seed, "at": float(at)}
    result["linearised"] = section_linearised(diagram, at, seed)
    parts = arm_loop.find_loop(diagram)
    if parts is not None:
        result["error_dynamics"] = section_error_dynamics(diagram, parts)
        if parts.trajectory is not None:
            result["sampled_loop"] = section_sampled_loop(diagram, parts, result["linearised"]["t"], seed)
            ideal_z = result["error_dynamics"]["poles_z"][0][0]
            result["arm_loop"], result["payload"] = section_arm_loop(diagram, parts, seed, ideal_z)
    eta = section_eta_limit(diagram, seed, measure, log)
    if eta is not None:
        result["eta_limit"] = eta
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
           "PAYLOAD_MASSES", "PATH_POINTS"]
