"""The measured η edge: the largest learning rate at which the full nonlinear loop of a diagram
stays within its limits through the end of its run (two cycles of the paper's diagrams).

Each round runs several candidate η as batch rows of one Simulator (NNPrefilter's η takes one
value per row); the bracket [largest stable, smallest diverging] shrinks by a factor of
(rows + 1) in log η per round, i.e. log2(rows + 1) bisection steps. A row that diverges is
isolated here: the rows still running continue from their own state in a smaller batch.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.diagram import Diagram
from ..core.errors import DivergenceError
from .export import OneStepMap, rebuilt, with_params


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


def run_candidates(diagram: Diagram, nn: str, etas, form: str, *, seed: int = 0,
                   steps: int | None = None) -> list[Candidate]:
    """Run the diagram once with one batch row per η (gradient form ``form``); return which
    rows left the diagram's limits (or became non-finite) and when. ``steps`` defaults to the
    diagram's duration.

    The limits are checked here, row by row, after every tick, with the scheduler's rule
    (|signal| > bound). When rows diverge, the rows still running carry on from their state in
    a new Simulator without them (same tick), so one diverging η never stops the others."""
    etas = np.asarray(etas, dtype=float)
    if steps is None:
        steps = int(round(diagram.duration / diagram.T))
    limits = list(diagram.limits.items())
    diverged: list[float | None] = [None] * len(etas)
    alive = list(range(len(etas)))

    def simulator(rows, x=None, k=0):
        d = rebuilt(with_params(diagram, nn, eta=etas[rows], gradient=form), limits=False)
        step = OneStepMap(d, seed=seed, batch=len(rows))
        if x is not None:
            step.write_state(x)
        step.sim.k = k
        return step

    step = simulator(alive)
    k = 0
    while k < steps and alive:
        before = step.read_state()
        try:
            step.sim.step(1)
        except DivergenceError as exc:   # non-finite within one tick: drop the row, redo tick k
            diverged[alive[exc.batch_index]] = k * diagram.T
            keep = [i for i in range(len(alive)) if i != exc.batch_index]
            alive = [alive[i] for i in keep]
            if alive:
                step = simulator(alive, before[keep], k)
            continue
        bad = np.zeros(len(alive), dtype=bool)
        for sig, bound in limits:
            bad |= ~np.all(np.abs(step.sim.view(sig)) <= bound, axis=1)  # NaN fails too
        k += 1
        if bad.any():
            for i in np.nonzero(bad)[0]:
                diverged[alive[i]] = (k - 1) * diagram.T
            keep = np.nonzero(~bad)[0]
            after = step.read_state()
            alive = [alive[i] for i in keep]
            if alive:
                step = simulator(alive, after[keep], k)
    return [Candidate(float(e), t) for e, t in zip(etas, diverged)]


def measured_edge(diagram: Diagram, nn: str, form: str, guess: float, *, seed: int = 0,
                  rows: int = 7, refine_rows: int = 15, rounds: int = 1, span: float = 8.0,
                  max_rounds: int = 6, steps: int | None = None) -> EdgeSearch:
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
        tried += run_candidates(diagram, nn, etas, form, seed=seed, steps=steps)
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
