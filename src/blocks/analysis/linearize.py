"""Operating points of a diagram and the linearisation of its one-step map.

The linearised one-step map about (t_k, x_k, u_k) is x[k+1] ≈ x_k⁺ + A (x − x_k) + B (u − u_k):
``control.linearize`` of :func:`blocks.to_control` gives it. :func:`central_jacobian` is an
independent, batched central-difference Jacobian of the same map (every perturbation is a
batch row of one Simulator step), used where many linearisations are needed at once and to
check python-control's forward differences.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.diagram import Diagram
from ..core.errors import DiagramError, DivergenceError, SimulationError
from .export import OneStepMap, to_control

STABILITY_TOL = 1e-6  # |λ| this close to 1 is marginal: python-control linearises by forward
# differences with a step of 1e-6, so eigenvalues carry errors of that order


def complex_pairs(z) -> list[list[float]]:
    """Complex numbers (eigenvalues, poles) as [re, im] pairs, for JSON."""
    return [[float(np.real(v)), float(np.imag(v))] for v in np.atleast_1d(z)]


@dataclass
class OperatingPoint:
    """State x (diagram state vector) and Inport values u at tick k, t = k·T (s)."""

    k: int
    t: float
    x: np.ndarray
    u: np.ndarray


def operating_point(diagram: Diagram, at: float = 0.0, *, seed: int | None = None,
                    duration: float | None = None, ticks: int | None = None) -> OperatingPoint:
    """The state the scheduler reaches at time ``at`` (s) of a run with ``seed`` (default: the
    diagram's).

    Raises DiagramError (bad input) for a diagram with no state, a time outside the run
    (0 … ``duration``, the diagram's by default), a run that diverges or that a block ends
    (RunTerminated) before ``at``, or a non-finite state.
    """
    step = OneStepMap(diagram, seed=seed, ticks=ticks)  # ticks: a lifted multirate map's
    seed = step.seed
    if step.layout.n_states == 0:
        raise DiagramError("the diagram has no state, so there is no one-step map to linearise")
    if duration is None:
        duration = diagram.duration
    if not np.isfinite(at) or at < 0 or (duration is not None and at > duration + 1e-9 * diagram.T):
        span = f"0 … {duration:g} s" if duration is not None else "t ≥ 0"
        raise DiagramError(f"--at {at:g} s is outside the run ({span})")
    k = int(round(at / diagram.T))
    sim = step.sim
    sim.reset(seed)
    try:
        if k:
            sim.step(k)
    except (DivergenceError, SimulationError) as exc:
        raise DiagramError(f"the run stops before t = {at:g} s, so there is no finite operating "
                           f"point there: {exc}") from None
    if sim.status == "terminated":  # a block ended the run: its state is of an earlier tick
        ended = sim.terminations[-1]
        raise DiagramError(f"the run stops before t = {at:g} s, so there is no operating point "
                           f"there: block '{ended['block']}' ended the run at t = "
                           f"{ended['time']:g} s ({ended['message']})")
    x = step.read_state()[0]
    if not np.all(np.isfinite(x)):
        bad = step.layout.state_labels()[int(np.argmax(~np.isfinite(x)))]
        raise DiagramError(f"the operating point at t = {k * diagram.T:g} s is not finite "
                           f"({bad} = {x[~np.isfinite(x)][0]})")
    u = np.concatenate([sim.signal(s)[0] for s in step.layout.inputs]) if step.layout.inputs \
        else np.zeros(0)
    return OperatingPoint(k, k * diagram.T, x, u)


def linearize(diagram: Diagram, op: OperatingPoint, *, seed: int | None = None):
    """``control.linearize`` of the diagram's one-step map about ``op`` (a discrete
    StateSpace with dt = T, states/inputs/outputs named as in :func:`blocks.to_control`);
    ``seed`` as for :func:`blocks.to_control`."""
    import control

    sys = to_control(diagram, seed=seed)
    if op.u.size == 0:
        sys, u = _with_an_unused_input(sys), np.zeros(1)
    else:
        u = op.u
    return control.linearize(sys, op.x, u, t=op.t, copy_names=True)


#: the input an autonomous diagram's linearisation is given (it enters nowhere: B = 0, D = 0)
UNUSED_INPUT = "unused"


def _with_an_unused_input(sys):
    """``sys`` (no inputs) with one input that enters nowhere: python-control 0.10 cannot hold
    a StateSpace with no inputs and one state or one output (a (1, 0) matrix loses its shape),
    so an autonomous diagram is linearised with an input column of zeros."""
    import control

    return control.nlsys(lambda t, x, u, params: sys.updfcn(t, x, u[:0], params),
                         lambda t, x, u, params: sys.outfcn(t, x, u[:0], params),
                         inputs=[UNUSED_INPUT], outputs=sys.output_labels, states=sys.state_labels,
                         dt=sys.dt, name=sys.name)


def spectrum(A: np.ndarray | object) -> dict:
    """Eigenvalues (python-control's poles of the discrete system), spectral radius and a
    verdict: 'stable' (ρ < 1), 'marginal' (ρ = 1 within STABILITY_TOL) or 'unstable'."""
    import control

    if not hasattr(A, "poles"):
        n = len(A)
        A = control.ss(A, np.zeros((n, 1)), np.zeros((1, n)), 0.0, True)
    sys = A
    poles = np.asarray(control.poles(sys))
    radius = float(np.max(np.abs(poles))) if poles.size else 0.0
    verdict = "stable" if radius < 1 - STABILITY_TOL else (
        "marginal" if radius <= 1 + STABILITY_TOL else "unstable")
    return {"eigenvalues": poles, "spectral_radius": radius, "verdict": verdict}


def central_jacobian(step: OneStepMap, k: int, x: np.ndarray, u: np.ndarray | None = None,
                     *, rel_step: float = 1e-6, columns: slice | None = None) -> np.ndarray:
    """∂x[k+1]/∂x[k] of the scheduler's tick by central differences, for several points at once.

    ``x``: (points, n) states, ``u``: (points, m) inputs (or None); ``step`` must have batch
    = points · 2 · (number of columns). ``columns`` restricts the state columns perturbed (the
    others of the returned (points, n, n) array are left at 0). Step per column:
    rel_step · max(1, ``|x_i|``). A perturbed state at which the tick diverges (non-finite, or a
    signal beyond its limit) has no difference quotient: DivergenceError naming the point, the
    state perturbed and the block and signal.
    """
    x = np.atleast_2d(np.asarray(x, dtype=float))
    points, n = x.shape
    cols = np.arange(n)[columns] if columns is not None else np.arange(n)
    nc = len(cols)
    if step.batch != points * 2 * nc:
        raise ValueError(f"the one-step map needs batch {points * 2 * nc}, has {step.batch}")
    h = rel_step * np.maximum(1.0, np.abs(x[:, cols]))          # (points, nc)
    X = np.repeat(x, 2 * nc, axis=0).reshape(points, 2, nc, n)
    idx = np.arange(nc)
    X[:, 0, idx, cols] += h
    X[:, 1, idx, cols] -= h
    U = None
    if u is not None and np.size(u):
        u = np.atleast_2d(np.asarray(u, dtype=float))
        U = np.repeat(u, 2 * nc, axis=0)
    _, Xn = step(k, X.reshape(-1, n), U)
    labels = step.layout.state_labels()

    def perturbation(row: int) -> str:  # rows are (point, +h / -h, column), as X is laid out
        point, rest = divmod(row, 2 * nc)
        side, c = divmod(rest, nc)
        return f"point {point}, state {labels[cols[c]]} {'+-'[side]} {h[point, c]:.3g}"

    step.raise_divergence(perturbation)
    Xn = Xn.reshape(points, 2, nc, n)
    J = np.zeros((points, n, n))
    J[:, :, cols] = np.transpose((Xn[:, 0] - Xn[:, 1]) / (2 * h[:, :, None]), (0, 2, 1))
    return J


__all__ = ["OperatingPoint", "operating_point", "linearize", "spectrum", "central_jacobian",
           "complex_pairs"]
