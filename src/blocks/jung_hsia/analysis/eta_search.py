"""The measured η edge: the largest learning rate at which the full nonlinear loop of a diagram
stays within its limits through the end of its run (two cycles of the paper's diagrams).

Each round runs several candidate η as batch rows of one Simulator (NNPrefilter's η takes one
value per row); the bracket [largest stable, smallest diverging] shrinks by a factor of
(rows + 1) in log η per round, i.e. log2(rows + 1) bisection steps. A row that diverges is
set aside by the Simulator while the others run on.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from blocks.core.diagram import Diagram
from blocks.core.errors import DivergenceError
from blocks.core.simulator import Simulator
from blocks.analysis.export import ANALYSIS_ENGINE, diagram_seed, with_params


@dataclass
class Candidate:
    eta: float
    diverged_at: float | None   # s; None: stable through the whole run

    @property
    def stable(self) -> bool:
        return self.diverged_at is None


@dataclass
class EdgeSearch:
    form: str
    edge: float                       # geometric mean of the final bracket
    bracket: tuple[float, float]      # (largest stable η, smallest diverging η)
    bisection_steps: float            # log2 of (initial / final) bracket ratio
    candidates: list[Candidate] = field(default_factory=list)
    rounds: int = 0

    def monotone(self) -> bool:
        """Every stable η tried lies below every diverging one."""
        div = [c.eta for c in self.candidates if not c.stable]
        return all(c.eta < min(div) for c in self.candidates if c.stable) if div else True


def run_candidates(diagram: Diagram, nn: str, etas, form: str, *, seed: int | None = None,
                   steps: int | None = None, engine: str = ANALYSIS_ENGINE) -> list[Candidate]:
    """Run the diagram once with one batch row per η (gradient form ``form``); return which
    rows left the diagram's limits (or became non-finite) and when. ``steps`` defaults to the
    diagram's duration; ``seed`` the diagram's (:func:`~blocks.analysis.export.diagram_seed`)
    unless given. The Simulator sets a diverged row aside and runs the others on.

    ``engine``: the compiled engine gives the numpy engine's verdicts ten times faster; without
    a C compiler the numpy engine is used."""
    etas = np.asarray(etas, dtype=float)
    seed = diagram_seed(diagram, seed)
    d = with_params(diagram, nn, eta=etas, gradient=form)
    sim = Simulator(d, batch=len(etas), seed=seed, engine=engine)  # compiled falls back itself
    try:
        sim.run(steps=steps)  # None: the diagram's duration
    except DivergenceError:   # every row diverged
        pass
    times = {dv["row"]: float(dv["time"]) for dv in sim.divergences}
    return [Candidate(float(e), times.get(i)) for i, e in enumerate(etas)]


def measured_edge(diagram: Diagram, nn: str, form: str, guess: float, *, seed: int | None = None,
                  rows: int = 7, refine_rows: int = 15, rounds: int = 1, span: float = 8.0,
                  max_rounds: int = 6, steps: int | None = None,
                  engine: str = ANALYSIS_ENGINE) -> EdgeSearch:
    """Bracket and shrink the stability edge in η around ``guess`` (e.g. the prediction).

    Round 1 spreads ``rows`` candidates over [guess/span, guess·span] (log spaced); while every
    candidate is stable (or every one diverges) the window moves up (down) by span²; then each
    of ``rounds`` further rounds puts ``refine_rows`` candidates inside the bracket. With the
    defaults the bracket shrinks from span² to (span^(2/6))^(1/16): 6.6 bisection steps in
    two batched runs.
    """
    tried: list[Candidate] = []
    lo = hi = None
    window = (guess / span, guess * span)
    first_window = None
    n_round = refining = 0
    while n_round < max_rounds + rounds:
        if lo is not None and hi is not None:
            if refining >= rounds:
                break
            etas = np.geomspace(lo, hi, refine_rows + 2)[1:-1]
            refining += 1
        else:
            etas = np.geomspace(*window, rows)
        n_round += 1
        tried += run_candidates(diagram, nn, etas, form, seed=seed, steps=steps, engine=engine)
        stable = [c.eta for c in tried if c.stable]
        unstable = [c.eta for c in tried if not c.stable]
        # the largest stable η, and the smallest diverging η above it (a diverging η below a
        # stable one is reported by monotone(), not taken as the edge)
        lo = max(stable) if stable else None
        above = [e for e in unstable if lo is None or e > lo]
        hi = min(above) if above else None
        if lo is None or hi is None:
            shift = span * span if hi is None else 1.0 / (span * span)
            window = (window[0] * shift, window[1] * shift)
        elif first_window is None:
            first_window = window[1] / window[0]
    if lo is None or hi is None:
        return EdgeSearch(form, float("nan"), (lo or float("nan"), hi or float("nan")), 0.0,
                          tried, n_round)
    # bisection steps: halvings of log η from the bracketing window to the final bracket
    halvings = float(np.log2(np.log(first_window) / np.log(hi / lo)))
    return EdgeSearch(form, float(np.sqrt(lo * hi)), (float(lo), float(hi)), halvings, tried,
                      n_round)


__all__ = ["Candidate", "EdgeSearch", "run_candidates", "measured_edge"]
