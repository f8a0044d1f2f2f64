"""The paper's sections of ``blocks analyze``, registered with the toolkit's analysis
(:mod:`blocks.analysis.sections`) when the study is imported:

2. ``error_dynamics``: eq. 5 from the ComputedTorque block's gains (any computed-torque loop),
   and again from the law's linearisation at analysis points (``from_points``);
3. ``sampled_loop``: the loop with a perfect model against the ZOH of eq. 5, for T, T/2, T/4;
4. ``arm_loop`` (with ``payload``): the true plant under computed torque along one period of
   the trajectory, and against payload mass (3 and 4 need a trajectory source);
5. ``eta_limit``: the learning loop's η edge, predicted by a linear model and, with
   ``measure``, measured by bisection over real runs (diagrams with an NNPrefilter).
"""
from __future__ import annotations

import time

import numpy as np

from blocks.analysis.linearize import complex_pairs
from blocks.analysis.sections import AnalysisContext, register_section
from blocks.core.diagram import Diagram
from blocks.core.params import positive_vector
from . import arm_loop, error_dynamics, eta_search, figures, learning, report

PAYLOAD_MASSES = np.linspace(0.0, 40.0, 9)   # kg
PATH_POINTS = 64                              # ≥ 50 survive the friction screen on our paths


def has_loop(diagram: Diagram) -> bool:
    """A ComputedTorque block driving a PumaPlant (:func:`~.arm_loop.find_loop`)."""
    return arm_loop.find_loop(diagram) is not None


def has_loop_and_path(diagram: Diagram) -> bool:
    """A computed-torque loop with a trajectory source to linearise along."""
    parts = arm_loop.find_loop(diagram)
    return parts is not None and parts.trajectory is not None


def has_learning_loop(diagram: Diagram) -> bool:
    """An NNPrefilter and a trajectory source (:func:`~.learning.learning_parts`)."""
    return learning.learning_parts(diagram) is not None


def _gains(diagram: Diagram, ct: str) -> tuple[np.ndarray, np.ndarray]:
    blk = diagram.blocks[ct]
    return positive_vector(blk, "K_P", 3), positive_vector(blk, "K_D", 3)


def section_error_dynamics(diagram: Diagram, context: AnalysisContext) -> dict:
    """Section 2: eq. 5's poles, ω_n, ζ, step measures and margins per joint (python-control)."""
    parts = arm_loop.find_loop(diagram)
    out = error_dynamics.error_dynamics(*_gains(diagram, parts.ct), diagram.T)
    out["block"] = parts.ct
    # the same eq. 5 from the toolkit's analysis points: the law linearised where the
    # one-step map is (section 1's time)
    out["from_points"] = error_dynamics.law_linearisation(
        diagram, parts.ct, at=context.result["linearised"]["t"], seed=context.seed)
    return {"error_dynamics": out}


def section_sampled_loop(diagram: Diagram, context: AnalysisContext) -> dict:
    """Section 3: the perfect-model loop at the linearised section's time against eq. 5's ZOH."""
    parts = arm_loop.find_loop(diagram)
    res = arm_loop.hold_effect(diagram, parts, context.result["linearised"]["t"],
                               *_gains(diagram, parts.ct), seed=context.seed)
    rows = res["rows"]
    for r in rows:
        r["_eig"] = r.pop("eigenvalues")
        r["_ideal"] = r.pop("ideal_eigenvalues")
    ratios = [rows[i]["matrix_gap"] / rows[i + 1]["matrix_gap"] for i in range(len(rows) - 1)]
    eig_ratios = [rows[i]["eigenvalue_gap"] / rows[i + 1]["eigenvalue_gap"] for i in range(len(rows) - 1)]
    return {"sampled_loop": {
        "t": res["t"],
        "T": [r["T"] for r in rows],
        "eigenvalues": [complex_pairs(r["_eig"]) for r in rows],
        "ideal_eigenvalues": [complex_pairs(r["_ideal"]) for r in rows],
        "eigenvalue_gap": [r["eigenvalue_gap"] for r in rows],
        "matrix_gap": [r["matrix_gap"] for r in rows],
        "matrix_gap_per_second": [r["matrix_gap"] / r["T"] for r in rows],
        "matrix_gap_ratio": ratios, "eigenvalue_gap_ratio": eig_ratios,
        "_plot": {"rows": rows}}}


def section_arm_loop(diagram: Diagram, context: AnalysisContext) -> dict:
    """Section 4: ``arm_loop`` (spectral radius along the path, against section 2's ideal
    z-pole) and ``payload`` (its largest value for each of PAYLOAD_MASSES, kg)."""
    parts = arm_loop.find_loop(diagram)
    seed = context.seed
    path = arm_loop.along_path(diagram, parts, n_points=PATH_POINTS, seed=seed)
    smooth = ~path["non_smooth"]
    sweep = arm_loop.payload_sweep(diagram, parts, PAYLOAD_MASSES, n_points=PATH_POINTS, seed=seed)
    plant = diagram.blocks[parts.plant]
    arm = {"points": int(len(path["t"])), "smooth_points": int(smooth.sum()),
           "non_smooth_t": [float(t) for t in path["t"][~smooth]],
           "payload_mass": float(plant.payload_mass),
           "max_spectral_radius": path["max_spectral_radius"],
           "min_spectral_radius": float(path["spectral_radius"][smooth].min()),
           "ideal_pole_z": context.result["error_dynamics"]["poles_z"][0][0],
           "stable_along_path": bool(path["max_spectral_radius"] < 1.0),
           "_plot": {"t": path["t"], "eigenvalues": path["eigenvalues"], "non_smooth": path["non_smooth"]}}
    return {"arm_loop": arm, "payload": sweep}


def section_eta_limit(diagram: Diagram, context: AnalysisContext) -> dict:
    """Section 5: the learning loop model's predicted η edge per gradient form and, with
    ``context.measure``, the edge measured by bisection over real runs."""
    seed, log = context.seed, context.log
    setup, nn, traj = learning.setup_from(diagram, seed)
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
        if context.measure:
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
    return {"eta_limit": out}


# the order of the report's sections 2-5: arm_loop reads error_dynamics' ideal pole
register_section("error_dynamics", applies=has_loop, compute=section_error_dynamics,
                 report=report.error_dynamics_report, summary=report.error_dynamics_summary,
                 figures=figures.error_dynamics_figures)
register_section("sampled_loop", applies=has_loop_and_path, compute=section_sampled_loop,
                 report=report.sampled_loop_report, figures=figures.sampled_loop_figures)
register_section("arm_loop", applies=has_loop_and_path, compute=section_arm_loop,
                 report=report.arm_loop_report, summary=report.arm_loop_summary,
                 figures=figures.arm_loop_figures)
register_section("eta_limit", applies=has_learning_loop, compute=section_eta_limit,
                 report=report.eta_limit_report, summary=report.eta_limit_summary,
                 figures=figures.eta_limit_figures)

__all__ = ["PAYLOAD_MASSES", "PATH_POINTS", "section_error_dynamics", "section_sampled_loop",
           "section_arm_loop", "section_eta_limit"]
