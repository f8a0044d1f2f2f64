"""The learning loop's η edge from the whole loop: every state of the diagram (the plant's q, q̇,
q̈, every weight of both NN layers, their momenta, the cached pass) perturbed along the orbit
of the second period, its period map linearised, its spectrum against η.

What is computed, for a diagram, a learning rate η and a gradient form:

1. the run of the first period (t = 0 … P) alone, which puts the loop on the orbit it follows
   at that η (the weights have learned the trajectory; the second period is what Tables 1–2
   measure);
2. the period map x(P) → x(2P), differentiated by forward differences: one batch row per
   state, each started at x(P) + h_i e_i (h_i = 1e-6·(1 + ``|x_i(P)|``)), and one row at x(P),
   run together through the second period. The columns (x_i(2P) − x(2P))/h_i form M, the
   product of the loop's one-step Jacobians along the orbit (the monodromy), computed by
   the real loop (both engines: the compiled one by default) rather than multiplied out;
3. its eigenvalues. Many are exactly 1 and stay there for every η: weight directions the
   learning never sees (their outputs leave the error equation unchanged, or the error they
   make is never corrected). They neither grow nor decay, so they say nothing about the
   edge. The edge is where an eigenvalue first leaves the unit circle by more than
   :data:`GROWTH` per period, the loop's growth over the period of its most unstable mode.

The predicted edge is the smallest η at which the whole loop is unstable: a mode grows, or
the loop has no orbit (its first period leaves the limits, a start-up transient the
linearisation cannot see); a few η per batched run. The states that dominate the unstable mode
are the largest entries of its eigenvector, each state scaled by its step h_i so that units do
not decide.

The period map is differentiated by finite differences, so it is only as good as the loop is
smooth: friction's sgn(q̇) jumps where a joint's velocity changes sign inside a substep, and a
perturbation that moves such a crossing makes a difference of O(1)/h_i. The residual forms'
spectra do not change with h_i (1e-9 … 1e-4); the literal forms' do (the report says so).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from blocks.analysis.export import ANALYSIS_ENGINE, Layout, diagram_seed, is_flag, with_params
from blocks.core.errors import DivergenceError
from blocks.core.simulator import Simulator

#: a mode grows if |λ| > 1 + GROWTH per period of 800 ticks (1.2e-4 per tick). Below that are
#: the neutral eigenvalues (1 to the finite differences' accuracy, 1e-6) and slow drifts of
#: the hidden weights (1.0034 per period in Scheme B at η = 0.06), which take hundreds of
#: periods to matter; at an edge the growing mode jumps from about 0 to far above 1
GROWTH = 0.1
REL_STEP = 1e-6


@dataclass
class PeriodMap:
    """The linearised period map at one η: eigenvalues, the largest growing one's modulus
    (1.0 when none grows; inf when the run itself diverged) and its dominant states."""

    eta: float
    eigenvalues: np.ndarray
    radius: float                  # max |λ| over the eigenvalues that are not neutral
    dominant: list[tuple[str, float]]  # (state label, share of the unstable mode's eigenvector)
    diverged: bool = False
    matrix: np.ndarray | None = None   # M[:, i] = ∂x(2P)/∂x_i(P), the states' order of Layout

    @property
    def grows(self) -> bool:
        return self.diverged or self.radius > 1.0 + GROWTH


def _states(diagram) -> tuple[list[str], list[str], Layout]:
    layout = Layout.of(diagram)
    signals = [s for s in layout.states if not is_flag(s)]
    labels = [f"{s}[{i}]" for s in signals for i in range(layout.widths[s])]
    return signals, labels, layout


def _read(sim, signals) -> np.ndarray:
    return np.concatenate([sim.signal(s) for s in signals], axis=1)


def period_maps(diagram, nn: str, etas, form: str, period_ticks: int, *, seed: int | None = None,
                engine: str = ANALYSIS_ENGINE) -> list[PeriodMap]:
    """The linearised period map over the second period of ``diagram`` at each η of ``etas``
    (gradient form ``form``), all η in two batched runs: the first period (one row per η),
    then the second (one row per η and state, plus one unperturbed)."""
    etas = [float(e) for e in etas]
    seed = diagram_seed(diagram, seed)
    signals, labels, _ = _states(diagram)
    d1 = with_params(diagram, nn, eta=np.asarray(etas), gradient=form)
    first = Simulator(d1, batch=len(etas), seed=seed, engine=engine)
    try:
        first.run(steps=period_ticks)
    except DivergenceError:
        pass
    gone = {dv["row"] for dv in first.divergences}
    x_P = _read(first, signals)                                   # (len(etas), n)
    n = x_P.shape[1]
    alive = [i for i in range(len(etas)) if i not in gone]
    out: dict[int, PeriodMap] = {i: PeriodMap(etas[i], np.array([]), float("inf"), [], True) for i in gone}
    if alive:
        rows = n + 1
        eta_rows = np.repeat([etas[i] for i in alive], rows)
        d2 = with_params(diagram, nn, eta=eta_rows, gradient=form)
        second = Simulator(d2, batch=len(eta_rows), seed=seed, engine=engine)
        steps = REL_STEP * (1.0 + np.abs(x_P[alive]))             # (alive, n)
        start = np.repeat(x_P[alive], rows, axis=0)
        for a in range(len(alive)):
            start[a * rows + 1 + np.arange(n), np.arange(n)] += steps[a]
        pos = 0
        for s in signals:
            w = second.signal(s).shape[1]
            second.view(s)[...] = start[:, pos:pos + w]
            pos += w
        for s in Layout.of(diagram).states:
            if is_flag(s):
                second.view(s)[...] = first.signal(s)[alive].repeat(rows, axis=0)
        second.k = first.k
        try:
            second.run(steps=period_ticks)
        except DivergenceError:
            pass
        x_2P = _read(second, signals)
        lost = {dv["row"] // rows for dv in second.divergences}
        for a, i in enumerate(alive):
            if a in lost and any(dv["row"] == a * rows for dv in second.divergences):
                out[i] = PeriodMap(etas[i], np.array([]), float("inf"), [], True)
                continue
            block = x_2P[a * rows:(a + 1) * rows]
            M = ((block[1:] - block[0]) / steps[a][:, None]).T   # M[:, i] = ∂x(2P)/∂x_i(P)
            out[i] = _spectrum(etas[i], M, steps[a], labels)
    return [out[i] for i in range(len(etas))]


def _spectrum(eta: float, M: np.ndarray, steps: np.ndarray, labels: list[str]) -> PeriodMap:
    if not np.all(np.isfinite(M)):  # a perturbed row left the limits: that mode grows
        return PeriodMap(eta, np.array([]), float("inf"), [], True)
    lam, vec = np.linalg.eig(M)
    neutral = np.abs(lam - 1.0) <= GROWTH
    active = np.where(~neutral)[0]
    if len(active) == 0:
        return PeriodMap(eta, lam, 1.0, [], matrix=M)
    j = active[np.argmax(np.abs(lam[active]))]
    v = np.abs(vec[:, j]) / steps        # in units of each state's step, so units do not decide
    share = v / v.sum()
    top = np.argsort(share)[::-1][:6]
    return PeriodMap(eta, lam, float(np.abs(lam[j])), [(labels[k], float(share[k])) for k in top], matrix=M)


def predicted_edge(diagram, nn: str, form: str, period_ticks: int, guess: float, *,
                   seed: int | None = None, per_round: int = 3, max_rounds: int = 2,
                   span: tuple[float, float] = (1 / 16, 4.0), engine: str = ANALYSIS_ENGINE) -> dict:
    """The smallest η at which the whole loop is unstable: its period map has a growing mode
    (:data:`GROWTH`) or it has no orbit to linearise (the first period leaves the diagram's
    limits). Round 1 puts ``per_round`` η over [guess·span[0], guess·span[1]] (``guess``: the
    simple model's prediction); while no η (every η) is stable the window moves down (up)
    by its width; once bracketed, one round puts ``per_round`` η inside the bracket. At most
    ``max_rounds`` batched rounds.

    Returns ``predicted_whole_loop`` (the bracket's geometric mean; None if no η tried was
    stable, or none unstable), ``bracket``, ``decided_by`` (``period map``: a growing mode
    at the bracket's top; ``no orbit``: the first period left the limits there), the
    period map's ``radius`` at each η tried (inf: no orbit, or a perturbed row left the
    limits), the unstable mode's ``dominant`` states at the smallest η whose period map grows
    (``dominant_at_eta``), the number of ``states`` perturbed and the ``seconds`` taken."""
    start = time.perf_counter()
    tried: list[PeriodMap] = []
    lo = hi = None
    window = (guess * span[0], guess * span[1])
    refined = False
    for _ in range(max_rounds):
        if lo is not None and hi is not None:
            if refined:
                break
            etas = np.geomspace(lo, hi, per_round + 2)[1:-1]
            refined = True
        else:
            etas = np.geomspace(*window, per_round)
        etas = [e for e in etas if all(not np.isclose(e, p.eta, rtol=1e-9) for p in tried)]
        tried += period_maps(diagram, nn, etas, form, period_ticks, seed=seed, engine=engine)
        stable = [p.eta for p in tried if not p.grows]
        lo = max(stable) if stable else None
        above = [p.eta for p in tried if p.grows and (lo is None or p.eta > lo)]
        hi = min(above) if above else None
        if lo is None or hi is None:
            width = window[1] / window[0]
            shift = width if hi is None else 1.0 / width
            window = (window[0] * shift, window[1] * shift)
    tried.sort(key=lambda p: p.eta)
    at_hi = next((p for p in tried if p.eta == hi), None)
    first_growing = next((p for p in tried if p.grows and not p.diverged), None)
    return {"predicted_whole_loop": float(np.sqrt(lo * hi)) if lo is not None and hi is not None else None,
            "bracket": [lo, hi],
            "decided_by": None if at_hi is None or lo is None else ("no orbit" if at_hi.diverged else "period map"),
            "radius": [{"eta": p.eta, "radius": p.radius if np.isfinite(p.radius) else None,
                        "diverged": p.diverged} for p in tried],
            "dominant": [] if first_growing is None else [
                {"state": st, "share": w} for st, w in first_growing.dominant],
            "dominant_at_eta": None if first_growing is None else first_growing.eta,
            "slowest_stable": _slowest(tried),
            "states": next((int(len(p.eigenvalues)) for p in tried if len(p.eigenvalues)), None),
            "seconds": round(time.perf_counter() - start, 2)}


def _slowest(tried: list[PeriodMap]) -> dict | None:
    """The largest stable η's slowest non-neutral mode: its modulus and dominant states."""
    stable = [p for p in tried if not p.grows]
    if not stable:
        return None
    p = stable[-1]
    return {"eta": p.eta, "radius": p.radius, "dominant": [{"state": st, "share": w} for st, w in p.dominant]}


__all__ = ["GROWTH", "PeriodMap", "period_maps", "predicted_edge"]
