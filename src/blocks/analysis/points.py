"""Linear analysis points: the diagram between any signals the user names, as python-control
systems (Simulink Control Design's analysis points, found in the diagram's own graph).

A point is a signal ``block.port``: an output (every block it feeds) or an input (that one
branch of the wire). At an *input* point an additive perturbation w is injected (the blocks fed
from the signal see s + w); at an *output* point the signal the blocks see is measured (after
any perturbation injected there, so inputs=[s], outputs=[s] is the sensitivity at s). A *loop*
point opens the loop there: the blocks fed from s get an injected v instead, and the loop
transfer is L = −(s as produced) / v, so that the closed loop is ``control.feedback(L, 1)``
(python-control's negative-feedback convention), as Simulink's loop transfer is signed.

Everything is linearised about an operating point of the diagram's run: its state at time
``at`` (s), default t = 0, with sources and Inports at their values there. ``primed`` flags
(Differencer, trapezoidal and backward Integrator: "a previous tick exists") are taken as set,
i.e. the map from the second tick on, and are not states of the result (they are constants of
that map). A diagram made only of linear blocks gives its exact state-space form (differences
of unit moves of an affine map); any other is linearised by central differences of the
scheduler's tick (step 1e-6·max(1, ``|value|``)). Saturations are reported as in their linear
range or saturated at the operating point (:func:`saturation_state`). The rebuilt diagram runs
on the same scheduler (without the diagram's limits: a perturbation is not a divergence), so
nothing of a block's maths is re-implemented here. A multirate diagram is lifted to its rate
period (:func:`lifted_ticks`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.builder import DiagramBuilder
from ..core.diagram import Diagram
from ..core.errors import DiagramError
from ..core.flatten import SEP
from .export import (LINEAR_TYPES, SIGNAL_SEP, SOURCE_TYPES, Layout, OneStepMap, block_params,
                     diagram_seed, is_flag)
from .linearize import OperatingPoint, operating_point, spectrum

REL_STEP = 1e-6   # central differences of nonlinear diagrams: step per unit of |value|
_PREFIX = "_point"  # names of the blocks the analysis adds (not valid in YAML, so no clash)


@dataclass(frozen=True)
class Point:
    """A signal named by the user: ``source`` is the output that carries it ('block.port'),
    ``feeds`` the inputs (block, port) it reaches: all the source's where the user named an
    output, the one named where it was an input."""

    signal: str
    source: str
    feeds: tuple[tuple[str, str], ...]


def resolve(diagram: Diagram, signal: str) -> Point:
    """The :class:`Point` of ``signal`` ('block.port', an output or an input of the diagram).
    Anything else is a DiagramError naming it (and the block's ports)."""
    if not isinstance(signal, str) or "." not in signal:
        raise DiagramError(f"an analysis point is a signal 'block.port', got {signal!r}")
    block, _, port = signal.rpartition(".")
    if signal in diagram.aliases or block in diagram.subsystems:
        return _subsystem_point(diagram, signal)
    blk = diagram.blocks.get(block)
    if blk is None:
        raise DiagramError(f"analysis point '{signal}': no block '{block}' in the diagram",
                           block=block)
    if port in blk.output_ports:
        feeds = tuple((db, dp) for (db, dp), (sb, sp) in diagram.driver.items()
                      if (sb, sp) == (block, port))
        return Point(signal, signal, feeds)
    if port in blk.inputs:
        sb, sp = diagram.driver[(block, port)]
        return Point(signal, f"{sb}.{sp}", ((block, port),))
    known = ", ".join(list(blk.output_ports) + list(blk.inputs))
    raise DiagramError(f"analysis point '{signal}' is not a port of {blk.type_label()} "
                       f"'{block}' (its ports: {known})", block=block, port=port,
                       location=blk.location)


def _subsystem_point(diagram: Diagram, signal: str) -> Point:
    """A subsystem's port ('ctl.u' outside, 'ctl/u.y' inside) as the flat signal in its place,
    found as `record` and `limits` find it; at an input port that is the one branch of the
    wire into the subsystem (the blocks inside it that the port fed)."""
    (flat,) = diagram._resolve_signal(signal, None)
    point = resolve(diagram, flat)
    name, _, port = signal.rpartition(".")
    path, _, inner = name.rpartition(SEP)
    if name in diagram.subsystems and port in diagram.subsystems[name].inports:
        path = name
    elif not (path in diagram.subsystems and inner in diagram.subsystems[path].inports):
        return Point(signal, point.source, point.feeds)
    feeds = tuple(f for f in point.feeds if f[0].startswith(path + SEP))
    return Point(signal, flat, feeds)


def on_a_loop(diagram: Diagram, point: Point) -> bool:
    """Whether the signal at ``point`` comes back to itself: a path of wires from a block it
    feeds to the block that produces it (through states too: a loop with a delay is a loop)."""
    producer = point.source.rpartition(".")[0]
    succ: dict[str, set[str]] = {}
    for w in diagram.wires:
        succ.setdefault(w.src_block, set()).add(w.dst_block)
    seen, todo = set(), [b for b, _ in point.feeds]
    while todo:
        b = todo.pop()
        if b == producer:
            return True
        if b not in seen:
            seen.add(b)
            todo.extend(succ.get(b, ()))
    return False


def lifted_ticks(diagram: Diagram) -> int | None:
    """Ticks of the map the points linearise: None (one tick) for a single-rate diagram, else
    its rate period (the lcm of the blocks' ``every``): the multirate diagram lifted to its
    slowest period, inputs held over it and outputs taken at its first tick, where every block
    runs (so no held output is a hidden state)."""
    return diagram.rate_period if diagram.rate_period > 1 else None


def period(diagram: Diagram) -> float:
    """The sample time (s) of the systems the points give: T, or T times the rate period of a
    lifted multirate diagram."""
    return diagram.T * (lifted_ticks(diagram) or 1)


def is_linear(diagram: Diagram) -> bool:
    """Every block linear or a source: the one-step map is affine in (state, perturbations)."""
    return all(blk.type_label() in LINEAR_TYPES | SOURCE_TYPES for blk in diagram.blocks.values())


def _fresh_name(diagram: Diagram, base: str) -> str:
    name, i = base, 0
    while name in diagram.blocks:
        i += 1
        name = f"{base}_{i}"
    return name


@dataclass
class Opened:
    """The diagram rebuilt with the points' perturbation inputs (Inports after the diagram's
    own, in this order) and recording exactly ``measured`` (signals of the rebuilt diagram)."""

    diagram: Diagram
    n_own_inputs: int          # width of the diagram's own Inports, first in the input vector
    measured: list[str]


def opened(diagram: Diagram, inject: list[Point], measure: list[Point], *,
           break_at: Point | None = None, extra: tuple[str, ...] = ()) -> Opened:
    """The diagram with ``w_i`` added at every ``inject`` point (an Inport and a Sum), the
    blocks fed from ``break_at`` fed from an Inport v instead (the loop opened there), and
    recording ``measure`` (the value the fed blocks see) then ``extra`` (signals as named)."""
    from ..library import Inport, Sum

    builder = DiagramBuilder(diagram.T, name=diagram.name, source=diagram.source,
                             duration=diagram.duration, seed=diagram.seed, batch=diagram.batch,
                             texts=diagram.texts, overrides=diagram.overrides, spec=diagram.spec)
    for b, blk in diagram.blocks.items():
        builder.add(b, type(blk)(**block_params(blk)), location=blk.location,
                    param_locations=blk.param_locations)
    rewired: dict[tuple[str, str], str] = {}   # input -> the signal that now feeds it
    seen_as: dict[str, str] = {}               # point signal -> what its fed blocks see
    for i, p in enumerate(inject):
        w, s = _fresh_name(diagram, f"{_PREFIX}_w{i}"), _fresh_name(diagram, f"{_PREFIX}_sum{i}")
        builder.add(w, Inport(width=diagram.widths[p.source]))
        builder.add(s, Sum(signs="++"))
        builder.connect(rewired.get(p.feeds[0], p.source) if p.feeds else p.source, f"{s}.u1")
        builder.connect(f"{w}.y", f"{s}.u2")
        for feed in p.feeds:
            rewired[feed] = f"{s}.y"
        seen_as[p.signal] = f"{s}.y"
    if break_at is not None:
        v = _fresh_name(diagram, f"{_PREFIX}_v")
        builder.add(v, Inport(width=diagram.widths[break_at.source]))
        for feed in break_at.feeds:
            rewired[feed] = f"{v}.y"
    for wire in diagram.wires:
        dst = (wire.dst_block, wire.dst_port)
        builder.connect(rewired.get(dst, f"{wire.src_block}.{wire.src_port}"),
                        f"{wire.dst_block}.{wire.dst_port}", location=wire.location)
    measured = [p.source if p is break_at else seen_as.get(p.signal) or (
        rewired.get(p.feeds[0]) if p.signal != p.source else None) or p.source
        for p in measure] + list(extra)
    builder.record(*measured)
    own = sum(diagram.widths[s] for s in Layout.of(diagram).inputs)
    return Opened(builder.build(), own, measured)


def operating_state(diagram: Diagram, at, seed: int | None = None) -> OperatingPoint:
    """The operating point: the run's state at time ``at`` (s, on the sample grid) or, for an
    array, that state vector at t = 0 (ordered as :func:`blocks.initial_state`); the diagram's
    Inports at their values there. ``primed`` flags are set (see the module doc)."""
    ticks = lifted_ticks(diagram)
    if np.ndim(at) == 0:
        op = operating_point(diagram, float(at), seed=seed, ticks=ticks)
        if ticks and op.k % ticks:
            raise DiagramError(f"--at {float(at):g} s is inside a period of the diagram's slowest "
                               f"rate ({ticks} ticks, {ticks * diagram.T:g} s): the lifted map "
                               f"starts at multiples of it")
    else:
        step = OneStepMap(diagram, seed=seed, ticks=ticks)
        x = np.asarray(at, dtype=float).ravel()
        if x.size != step.layout.n_states:
            raise DiagramError(f"at= is a state vector of {x.size} values, and the diagram has "
                               f"{step.layout.n_states} states ({', '.join(step.layout.state_labels()[:4])}, …)")
        step.initial_state()
        u = np.concatenate([step.sim.signal(s)[0] for s in step.layout.inputs]) \
            if step.layout.inputs else np.zeros(0)
        op = OperatingPoint(0, 0.0, x, u)
    x = op.x.copy()
    for s, sl in Layout.of(diagram).state_slices().items():
        if is_flag(s):
            x[sl] = 1.0
    return OperatingPoint(op.k, op.t, x, op.u)


def values_at(diagram: Diagram, op: OperatingPoint, signals, seed: int | None = None) -> dict:
    """Each signal's value (1-D array) in the tick of ``op`` with the loop closed."""
    signals = list(dict.fromkeys(signals))
    if not signals:
        return {}
    o = opened(diagram, [], [], extra=tuple(signals))
    step = OneStepMap(o.diagram, seed=seed, ticks=lifted_ticks(diagram))
    y, _ = step(op.k, op.x[None], op.u[None] if op.u.size else None)
    step.raise_divergence(lambda row: "the operating point")
    out, pos = {}, 0
    for s in step.layout.outputs:
        w = o.diagram.widths[o.diagram.source_of(s)]
        out[s] = y[0, pos:pos + w]
        pos += w
    return out


def _jacobian(o: Opened, op: OperatingPoint, v0: np.ndarray, seed, linear: bool,
              states: bool = True, step: float | None = None):
    """[[A, B], [C, D]] of the opened diagram's tick about (op.x, [op.u, v0]) over its non-flag
    states (none where not ``states``: B and D only) and its perturbation inputs; also the
    labels of the states kept."""
    layout = Layout.of(o.diagram)
    keep = np.full(layout.n_states, bool(states))
    for s, sl in layout.state_slices().items():
        if is_flag(s):
            keep[sl] = False
    n, m = int(keep.sum()), layout.n_inputs - o.n_own_inputs
    cols = np.concatenate([np.flatnonzero(keep), layout.n_states + o.n_own_inputs + np.arange(m)])
    base = np.concatenate([op.x, op.u, v0])
    # an affine map's differences are exact for any step; unit moves keep round-off relative
    h = np.ones(len(cols)) if linear else REL_STEP * np.maximum(1.0, np.abs(base[cols]))
    if step is not None:
        h = np.full(len(cols), float(step))
    batch = 2 * len(cols)
    if batch == 0:
        raise DiagramError("the analysis has no state and no input to differentiate")
    P = np.tile(base, (batch, 1))
    idx = np.arange(len(cols))
    P[2 * idx, cols] += h
    P[2 * idx + 1, cols] -= h
    step = OneStepMap(o.diagram, seed=seed, batch=batch, ticks=lifted_ticks(o.diagram))
    nx = layout.n_states
    Y, Xn = step(op.k, P[:, :nx], P[:, nx:] if layout.n_inputs else None)
    labels = layout.state_labels() + [f"input {i}" for i in range(layout.n_inputs)]
    step.raise_divergence(lambda row: f"the perturbation {'+-'[row % 2]}{h[row // 2]:.3g} "
                                      f"of {labels[cols[row // 2]]}")
    F = np.hstack([Xn[:, keep], Y])
    J = ((F[0::2] - F[1::2]) / (2 * h[:, None])).T          # rows: (x_next kept, y)
    A, B = J[:n, :n], J[:n, n:]
    C, D = J[n:, :n], J[n:, n:]
    states = [lab for lab, k in zip(layout.state_labels(), keep) if k]
    return A, B, C, D, states


def _labels(o: Diagram, points: list[Point]) -> list[str]:
    return [f"{p.signal.replace('.', SIGNAL_SEP)}[{i}]" for p in points
            for i in range(o.widths[p.source])]


def _points(diagram: Diagram, signals, what: str) -> list[Point]:
    if isinstance(signals, str):
        signals = [signals]
    points = [resolve(diagram, s) for s in (signals or [])]
    if not points:
        raise DiagramError(f"to_control needs at least one {what} signal 'block.port'")
    return points


def between(diagram: Diagram, inputs, outputs, *, at=0.0, seed: int | None = None):
    """The diagram as a ``control.StateSpace`` (dt = T s) from additive perturbations at the
    ``inputs`` signals to the ``outputs`` signals, the rest of the loop closed, linearised about
    the operating point ``at`` (:func:`operating_state`). Inputs and outputs are labelled
    ``block:port[i]``, states ``block.state[i]``."""
    import control

    seed = diagram_seed(diagram, seed)
    ins, outs = _points(diagram, inputs, "input"), _points(diagram, outputs, "output")
    op = operating_state(diagram, at, seed)
    o = opened(diagram, ins, outs)
    v0 = np.zeros(sum(diagram.widths[p.source] for p in ins))
    A, B, C, D, states = _jacobian(o, op, v0, seed, is_linear(diagram))
    return control.ss(A, B, C, D, period(diagram), states=states, inputs=_labels(diagram, ins),
                      outputs=_labels(diagram, outs), name=diagram.name)


def feedthrough(diagram: Diagram, inputs, outputs, *, at=0.0, seed: int | None = None,
                step: float | None = None) -> np.ndarray:
    """D of :func:`between` alone: how the outputs move within the tick of the operating point
    per unit of perturbation at the inputs (outputs × inputs), e.g. a control law's
    linearisation; the states are not differentiated, so it costs one batched tick. ``step``
    (units of the inputs) replaces the central differences' default step: where the outputs
    are affine in the inputs any step is exact, and a larger one has less round-off."""
    seed = diagram_seed(diagram, seed)
    ins, outs = _points(diagram, inputs, "input"), _points(diagram, outputs, "output")
    op = operating_state(diagram, at, seed)
    v0 = np.zeros(sum(diagram.widths[p.source] for p in ins))
    return _jacobian(opened(diagram, ins, outs), op, v0, seed, is_linear(diagram), states=False,
                     step=step)[3]


def loop_transfer(diagram: Diagram, signal: str, *, at=0.0, seed: int | None = None):
    """The loop transfer L at ``signal`` with the loop opened there (``control.StateSpace``,
    dt = T s), signed so that the closed loop is ``control.feedback(L, 1)``, linearised about
    the operating point ``at``; the opened input v sits at the signal's operating value. A
    signal on no loop is a DiagramError naming it."""
    import control

    seed = diagram_seed(diagram, seed)
    point = _points(diagram, signal, "loop")[0]
    if not on_a_loop(diagram, point):
        raise DiagramError(f"analysis point '{point.signal}' lies on no loop: no path of wires "
                           f"leads from the blocks it feeds back to '{point.source}', so there "
                           f"is no loop to open there")
    op = operating_state(diagram, at, seed)
    v0 = values_at(diagram, op, [point.source], seed)[point.source]
    o = opened(diagram, [], [point], break_at=point)
    A, B, C, D, states = _jacobian(o, op, v0, seed, is_linear(diagram))
    labels = _labels(diagram, [point])
    return control.ss(A, B, -C, -D, period(diagram), states=states, inputs=labels, outputs=labels,
                      name=f"{diagram.name}_loop")


def _quiet(fn, *args, **kwargs):
    """python-control's call without its notices: z = 0 poles have no s-plane image (log 0),
    and stability_margins says when it falls back to frequency points; both are reported."""
    import warnings

    with warnings.catch_warnings(), np.errstate(divide="ignore", invalid="ignore"):
        warnings.simplefilter("ignore")
        return fn(*args, **kwargs)


def _finite(x) -> float | None:
    x = float(x)
    return x if np.isfinite(x) else (None if np.isnan(x) else x)


def damping(sys) -> list[dict]:
    """Each pole of a discrete system with python-control's ``damp``: z, its s-plane image
    log(z)/T (rad/s), ω_n (rad/s), ζ and the time constant 1/(ζ ω_n) (s; None where the pole
    does not decay). A pole at z = 0 (a pure delay) has no s-plane image: ω_n = inf."""
    import control

    wn, zeta, poles = _quiet(control.damp, sys, doprint=False)
    out = []
    for w, zt, p in zip(wn, zeta, poles):
        decay = float(w * zt) if np.isfinite(w) and np.isfinite(zt) else float("nan")
        out.append({"z": [float(p.real), float(p.imag)], "wn": _finite(w), "zeta": _finite(zt),
                    "time_constant": 1.0 / decay if decay > 0 else None})
    return out


def verdict(sys) -> str:
    """'stable', 'marginal' (a pole within 1e-6 of the unit circle: an integrator the loop does
    not close, e.g. behind a saturation) or 'unstable' (:func:`~.linearize.spectrum`)."""
    return spectrum(sys)["verdict"]


def frequency_grid(T: float, *around: float, points: int = 400) -> np.ndarray:
    """Frequencies (rad/s) from two decades below the lowest of ``around`` (and of 1 rad/s)
    up to the Nyquist frequency π/T."""
    low = min([1.0] + [w for w in around if w is not None and np.isfinite(w) and w > 0]) / 100
    return np.geomspace(low, np.pi / T, points)


def saturation_state(diagram: Diagram, op: OperatingPoint, seed=None) -> list[dict]:
    """Every block that is not linear (nor a source), and how it is at the operating point:
    a Saturation's elements each ``linear`` (inside its bounds: gain 1) or ``saturated``
    (at or beyond a bound: gain 0, nothing passes); any other block ``linearised``."""
    nonlinear = [b for b, blk in diagram.blocks.items()
                 if blk.type_label() not in LINEAR_TYPES | SOURCE_TYPES]
    sats = [b for b in nonlinear if diagram.blocks[b].type_label() == "Saturation"]
    seen = values_at(diagram, op, [f"{b}.u" for b in sats], seed)
    out = []
    for b in nonlinear:
        blk = diagram.blocks[b]
        entry = {"block": b, "type": blk.type_label()}
        if b in sats:
            u = seen[f"{b}.u"]
            lower, upper = np.broadcast_to(blk._lower, u.shape), np.broadcast_to(blk._upper, u.shape)
            where = ["saturated (upper)" if v >= hi else "saturated (lower)" if v <= lo else "linear"
                     for v, lo, hi in zip(u, lower, upper)]
            entry.update(input=u.tolist(), lower=lower.tolist(), upper=upper.tolist(),
                         elements=where, state="saturated" if any(w != "linear" for w in where)
                         else "linear")
        else:
            entry["state"] = "linearised"
        out.append(entry)
    return out


def is_zero(sys) -> bool:
    """Whether a discrete system's transfer is zero: its Markov parameters D, CB, …, CAⁿ⁻¹B
    all vanish (to 1e-12 of the largest matrix's scale)."""
    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    scale = 1e-12 * max(1.0, *(np.abs(M).max(initial=0.0) for M in (A, B, C, D)))
    if np.abs(D).max(initial=0.0) > scale:
        return False
    AkB = B
    for _ in range(A.shape[0]):
        if np.abs(C @ AkB).max(initial=0.0) > scale:
            return False
        AkB = A @ AkB
    return True


def _reachable_basis(A: np.ndarray, B: np.ndarray, tol: float) -> np.ndarray:
    """An orthonormal basis (columns) of the subspace reachable from B's columns through A:
    Krylov directions kept where their singular value is above ``tol``."""
    n = A.shape[0]
    V = np.zeros((n, 0))
    new = B
    for _ in range(n):
        new = new - V @ (V.T @ new)
        if new.size == 0:
            break
        U, sv, _ = np.linalg.svd(new, full_matrices=False)
        keep = U[:, sv > tol]
        if keep.shape[1] == 0:
            break
        V = np.hstack([V, keep])
        new = A @ keep
    return V


def minimal(sys, tol: float = 1e-8):
    """A minimal realisation of a state-space system (its reachable, then observable part,
    orthogonal projections; ``tol`` relative to the matrices' scale). python-control's own
    ``minreal`` needs slycot for state space, and its transfer-function form does not cancel
    the repeated poles at z = 1 of integrators, which make ``stability_margins`` of a loop
    with modes it does not see (other channels' loops closed) meaningless."""
    import control

    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    scale = tol * max(1.0, *(np.abs(M).max(initial=0.0) for M in (A, B, C)))
    V = _reachable_basis(A, B, scale)
    A, B, C = V.T @ A @ V, V.T @ B, C @ V
    U = _reachable_basis(A.T, C.T, scale)
    return control.ss(U.T @ A @ U, U.T @ B, C @ U, D, sys.dt)


def channel_loop(L, i: int):
    """The loop transfer of element ``i`` of a vector loop L with the other elements' loops
    closed (loop-at-a-time, as Simulink's and MATLAB's ``loopmargin``): v_i → s_i of
    ``feedback(L, K)`` with K closing every element but i."""
    import control

    if L.ninputs == 1:
        return L
    others = np.eye(L.ninputs)
    others[i, i] = 0.0
    return control.feedback(L, others)[i, i]


def margins(L, T: float) -> dict:
    """``control.stability_margins`` of a SISO loop L (discrete, T s) and its frequency
    response on :func:`frequency_grid` (under ``_plot``). Keys as :func:`loop_analysis`'s."""
    import control

    zero = is_zero(L)
    reduced = minimal(L)
    # python-control's margins move by ~1e-6 with the realisation (its frd fallback): keep the
    # loop's own where nothing is removed
    L = reduced if reduced.nstates < L.nstates else L
    gm, pm, sm, w_gm, w_pm, w_sm = (float("inf"), float("inf"), 1.0, float("nan"), float("nan"),
                                    float("nan")) if zero else _quiet(control.stability_margins, L)
    # python-control solves (zI − A) x = B at every frequency: fewer of them for a big loop
    omega = frequency_grid(T, w_gm, w_pm, points=400 if L.nstates <= 50 else 120)
    H = np.asarray(control.frequency_response(L, omega).complex).reshape(len(omega))
    return {"gain_margin": _finite(gm), "gain_margin_db": _finite(20 * np.log10(gm)) if gm > 0 else None,
            "phase_margin": _finite(pm), "wc_gain": _finite(w_gm), "wc_phase": _finite(w_pm),
            "stability_margin": _finite(sm), "w_stability_margin": _finite(w_sm), "zero_gain": zero,
            "_plot": {"omega": omega, "response": H}}


def loop_analysis(diagram: Diagram, signal: str, *, at=0.0, seed=None) -> dict:
    """The loop at ``signal`` as a control engineer reads it: the loop transfer L
    (:func:`loop_transfer`), its margins and crossovers (``control.stability_margins``), the
    closed loop ``feedback(L, 1)``'s poles with ζ, ω_n and time constants (``control.damp``),
    and the nonlinear blocks' state at the operating point. Frequencies in rad/s, the phase
    margin in degrees, the gain margin as a factor (and in dB). ``wc_gain`` is the frequency
    of the gain margin (where the phase crosses −180°), ``wc_phase`` that of the phase margin
    (where ``|L|`` crosses 1), as MATLAB's ``margin`` names them. A vector signal has margins per
    element with the other elements' loops closed (``channels``, :func:`channel_loop`); the
    top-level margins are then the smallest of them (``gain_margin`` the smallest gain margin,
    ``phase_margin`` the smallest phase margin, each with its frequency)."""
    import control

    seed = diagram_seed(diagram, seed)
    L = loop_transfer(diagram, signal, at=at, seed=seed)
    op = operating_state(diagram, at, seed)
    closed = control.feedback(L, np.eye(L.ninputs))
    channels = [margins(channel_loop(L, i), L.dt) for i in range(L.ninputs)]
    out = {"signal": signal, "t": op.t, "n_states": int(L.nstates), "width": int(L.ninputs)}
    gm = min(channels, key=lambda c: np.inf if c["gain_margin"] is None else c["gain_margin"])
    pm = min(channels, key=lambda c: np.inf if c["phase_margin"] is None else c["phase_margin"])
    out.update({k: gm[k] for k in ("gain_margin", "gain_margin_db", "wc_gain")})
    out.update({k: pm[k] for k in ("phase_margin", "wc_phase", "stability_margin",
                                   "w_stability_margin")})
    poles = np.asarray(control.poles(L))
    out.update(open_loop_unstable_poles=int(np.sum(np.abs(poles) > 1.0 + 1e-6)),
               stable=verdict(closed) == "stable", verdict=verdict(closed),
               zero_gain=all(c["zero_gain"] for c in channels), nyquist_frequency=np.pi / L.dt,
               closed_loop_poles=damping(closed), nonlinear=saturation_state(diagram, op, seed),
               _plot={"omega": channels[0]["_plot"]["omega"], "response": channels[0]["_plot"]["response"],
                      "channels": [c.pop("_plot") for c in channels]})
    if L.ninputs > 1:
        out["channels"] = channels
    return out


def io_analysis(diagram: Diagram, pairs, *, at=0.0, seed=None) -> list[dict]:
    """For each (input, output) pair of signals, the closed-loop transfer between them
    (:func:`between`): its poles with ζ, ω_n and time constants and, where it is stable, its
    step response measures (``control.step_info``: times in s, overshoot in %) and DC gain."""
    import control

    seed = diagram_seed(diagram, seed)
    out = []
    for inp, outp in pairs:
        sys = between(diagram, [inp], [outp], at=at, seed=seed)
        stable = verdict(sys) == "stable"
        entry = {"input": inp, "output": outp, "stable": stable, "verdict": verdict(sys),
                 "poles": damping(sys),
                 "step_info": None, "dc_gain": None}
        if stable:
            info = _quiet(control.step_info, sys)
            # settling to 2 % of a final value of 0 is undefined: python-control gives NaN
            entry["step_info"] = ({k: _finite(v) for k, v in info.items()} if isinstance(info, dict)
                                  else info)
            entry["dc_gain"] = np.asarray(control.dcgain(sys), dtype=float).tolist()
            t, y = control.step_response(sys).time, control.step_response(sys).outputs
            entry["_plot"] = {"t": np.asarray(t), "y": np.asarray(y)}
        out.append(entry)
    return out


__all__ = ["Point", "resolve", "on_a_loop", "is_linear", "lifted_ticks", "period", "opened", "operating_state", "values_at",
           "between", "feedthrough", "loop_transfer", "damping", "verdict", "is_zero", "minimal", "channel_loop", "margins", "saturation_state", "loop_analysis",
           "io_analysis", "frequency_grid"]
