"""Diagrams as python-control systems: the scheduler's one-step map as a discrete `nlsys`.

The state of a diagram is the concatenation of every block's declared states, in the order the
blocks were added (labels ``block.state[i]``); its inputs are the ``Inport`` blocks (labels ``block:y[i]``); its
outputs are the recorded signals (labels ``block:port[i]``: python-control does not allow
'.' in input and output names, it means 'subsystem.signal' there). One tick k of
the scheduler is the map (t = kT, x[k], u[k]) -> (y[k], x[k+1]); :class:`OneStepMap` evaluates
it on a Simulator whose state it sets and steps, so nothing of the run loop is re-implemented
here and python-control sees exactly what ``blocks run`` computes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.builder import DiagramBuilder
from ..core.diagram import Diagram
from ..core.errors import DiagramError, DivergenceError, SourceLocation
from ..core.flatten import boundary_ports
from ..core.simulator import Simulator

# block types whose one-step map is linear in (state, inputs); sources are exogenous signals
LINEAR_TYPES = frozenset({"Gain", "Sum", "Mux", "Demux", "UnitDelay", "Differencer",
                          "Integrator", "LTISystem", "Outport"})
SOURCE_TYPES = frozenset({"Constant", "Step", "Sine", "Inport"})
# python-control reserves '.' in input and output names for 'subsystem.signal'
SIGNAL_SEP = ":"
# The one-step map runs on auto (compiled where a block has C and a compiler works, numpy
# elsewhere): linearisations take thousands of evaluations, and the engines agree to 1e-12
# (tests/jung_hsia/compiled), far below the finite-difference steps.
ANALYSIS_ENGINE = "auto"
_RESET_EVERY = 4096  # evaluations between simulator resets, so its record never grows far


def _labels(signals: list[str], widths: dict[str, int], sep: str = ".") -> list[str]:
    return [f"{s.replace('.', sep)}[{i}]" for s in signals for i in range(widths[s])]


@dataclass(frozen=True)
class Layout:
    """Where the diagram's state, inputs and outputs sit in the vectors python-control sees."""

    states: tuple[str, ...]    # 'block.state' signals, concatenated in this order
    inputs: tuple[str, ...]    # 'block.y' of every Inport
    outputs: tuple[str, ...]   # 'block.y' of every Outport, or, without any, recorded signals
    widths: dict

    @classmethod
    def of(cls, diagram: Diagram) -> "Layout":
        states = tuple(f"{b}.{s}" for b, blk in diagram.blocks.items() for s in blk.states)
        inputs = tuple(f"{b}.{next(iter(blk.output_ports))}" for b, blk in diagram.blocks.items()
                       if getattr(blk, "external_input", False))
        # a subsystem's file alone: its Outports are its outputs, as where it is included
        outports = tuple(f"{b}.y" for b in boundary_ports(diagram.blocks)[1])
        return cls(states, inputs, outports or tuple(diagram.recorded), dict(diagram.widths))

    def size(self, signals) -> int:
        return sum(self.widths[s] for s in signals)

    @property
    def n_states(self) -> int:
        return self.size(self.states)

    @property
    def n_inputs(self) -> int:
        return self.size(self.inputs)

    def state_labels(self) -> list[str]:
        return _labels(list(self.states), self.widths)

    def input_labels(self) -> list[str]:
        return _labels(list(self.inputs), self.widths, SIGNAL_SEP)

    def output_labels(self) -> list[str]:
        return _labels(list(self.outputs), self.widths, SIGNAL_SEP)

    def state_slices(self) -> dict[str, slice]:
        """'block.state' -> its slice of the state vector."""
        out, pos = {}, 0
        for s in self.states:
            out[s] = slice(pos, pos + self.widths[s])
            pos += self.widths[s]
        return out


def is_flag(state_signal: str) -> bool:
    """States named 'primed' are 0/1 switches (Differencer, NNPrefilter: "a previous tick
    exists"), piecewise constant: there is no derivative with respect to them."""
    return state_signal.split(".")[-1] == "primed"


def diagram_seed(diagram: Diagram, seed: int | None = None) -> int:
    """The seed an analysis of the diagram uses: ``seed`` if given, else the diagram's own (as
    a run of it uses), or the one seed all its batch rows share. Rows with different seeds are
    different configurations: a DiagramError at the diagram's ``seed:`` (give ``seed=``, or
    analyse each row)."""
    if seed is not None:
        return seed
    seed = diagram.seed
    if isinstance(seed, (list, tuple)):
        if len(set(seed)) > 1:
            raise DiagramError(f"the diagram gives one seed per batch row ({', '.join(map(str, seed))}), and "
                               f"an analysis is of one configuration: give seed=, or analyse "
                               f"each row (analyze_rows)", param="seed",
                               location=_seed_location(diagram))
        seed = seed[0]
    return int(seed)


def _seed_location(diagram: Diagram) -> SourceLocation | None:
    """Where the diagram's seed is written: its ``seed:`` key, else its file (None: built in
    Python)."""
    spec = diagram.spec
    if spec is None:
        return None
    files = spec.files or ([diagram.source] if diagram.source else [])
    return spec.locations.get("seed") or (SourceLocation(files[-1], 1, 1) if files else None)


def _no_value_after_end(ended: dict) -> dict:
    """A Simulator's record of a row a block ended, in the form of a divergence record: the
    one-step map has no value there (the block did not update the row)."""
    return dict(ended, signal=None, value=float("nan"),
                message=f"block '{ended['block']}' ended the run at t = {ended['time']:.6g} s "
                        f"(tick {ended['tick']}, batch row {ended['row']}): {ended['message']}")


def _check_exportable(diagram: Diagram) -> None:
    if diagram.rate_period > 1:
        slow = next(b for b, blk in diagram.blocks.items() if blk.every > 1)
        # held outputs of a slow block would be hidden state: say so rather than export it wrong
        raise DiagramError("to_control exports single-rate diagrams only (this block runs "
                           "every few ticks and holds its outputs in between)", block=slow,
                           param="every", location=diagram.blocks[slow].location)


class OneStepMap:
    """The scheduler's tick as a function: ``(k, x, u) -> (y, x_next)`` for ``batch`` rows.

    It owns a Simulator of the diagram; each evaluation writes x and u into it, sets its
    tick to k and steps it once. Rows are independent (e.g. finite-difference perturbations),
    and every evaluation starts from the x and u it is given, whatever earlier ones did.
    x: (batch, n_states), u: (batch, n_inputs); returns y (batch, n_outputs), x_next alike.
    ``engine``: the Simulator's engine (default :data:`ANALYSIS_ENGINE`); ``seed``: the
    diagram's (:func:`diagram_seed`) unless given.

    A row the scheduler declares diverged in this tick (a non-finite output or next state, or
    a signal beyond its limit) has no value of the map: its y and x_next rows are NaN, and
    :attr:`divergences` lists it (the Simulator's record: ``row``, ``block``, ``signal``,
    ``message``) until the next evaluation; :meth:`raise_divergence` turns it into an error.
    A row that a block ends in this tick (:class:`~blocks.core.errors.RunTerminated`, e.g. an
    FMU's terminateSimulation) has no x_next either: it is NaN and listed alike, with
    ``signal`` None.
    """

    def __init__(self, diagram: Diagram, *, seed: int | None = None, batch: int = 1,
                 engine: str = ANALYSIS_ENGINE, ticks: int | None = None):
        # ticks: a multirate diagram's map over its whole rate period (lifted, see .points):
        # at the period's first tick every block runs, so no held output is hidden state there
        if ticks is None:
            _check_exportable(diagram)
        elif ticks % diagram.rate_period:
            raise ValueError(f"ticks = {ticks} is not a multiple of the rate period "
                             f"{diagram.rate_period}")
        self.ticks = ticks or 1
        seed = diagram_seed(diagram, seed)
        self.diagram, self.seed, self.batch = diagram, seed, batch
        self.layout = Layout.of(diagram)
        self.sim = Simulator(diagram, batch=batch, seed=seed, engine=engine)
        self._slices = self.layout.state_slices()
        self._count = 0
        self.divergences: list[dict] = []

    def initial_state(self) -> np.ndarray:
        """x[0] after reset and initialisation, shape (batch, n_states)."""
        self.sim.reset(self.seed)
        return self.read_state()

    def read_state(self) -> np.ndarray:
        parts = [self.sim.signal(s) for s in self.layout.states]
        return np.concatenate(parts, axis=1) if parts else np.zeros((self.batch, 0))

    def read_outputs(self) -> np.ndarray:
        parts = [self.sim.signal(s) for s in self.layout.outputs]
        return np.concatenate(parts, axis=1) if parts else np.zeros((self.batch, 0))

    def write_state(self, x: np.ndarray) -> None:
        for s, sl in self._slices.items():
            self.sim.view(s)[...] = x[:, sl]

    def __call__(self, k: int, x, u=None) -> tuple[np.ndarray, np.ndarray]:
        x = np.asarray(x, dtype=float).reshape(self.batch, -1)
        self._count += 1
        # a diverged or ended row stays frozen in the Simulator, and its arena row holds a
        # running row's copy (Constant outputs too); a run that has ended runs no more ticks:
        # only a reset gives every row its own values back
        sim = self.sim
        if (self._count % _RESET_EVERY == 0 or sim.divergences or sim.terminations
                or sim.status == "terminated"):
            sim.reset(self.seed)  # empties the record; every value is written below
        self.write_state(x)
        if self.layout.inputs:
            u = np.asarray(u, dtype=float).reshape(self.batch, -1)
            pos = 0
            for s in self.layout.inputs:
                w = self.layout.widths[s]
                self.sim.set_input(s, u[:, pos:pos + w])
                pos += w
        self.sim.k = int(k)
        y = None
        try:
            self.sim.step(1)
            y = self.read_outputs()  # a lifted map's output is its first tick's
            if self.ticks > 1 and self.sim.status != "terminated":  # diverged rows stay frozen
                self.sim.step(self.ticks - 1)
        except DivergenceError:
            if not self.sim.divergences:  # raised by a block itself (an FMU), not per row
                raise
            if y is None:
                y = self.read_outputs()
        self.divergences = [dict(d) for d in self.sim.divergences] + [
            _no_value_after_end(d) for d in self.sim.terminations]
        x_next = self.read_state()
        for d in self.divergences:
            y[d["row"]] = x_next[d["row"]] = np.nan
        return y, x_next

    def raise_divergence(self, where=None) -> None:
        """Raise DivergenceError for the first row of the last evaluation that diverged (none:
        return). ``where(row)`` says what that row was (e.g. which perturbation); the message
        names it, then the block and signal."""
        if not self.divergences:
            return
        d = self.divergences[0]
        what = f"{where(d['row'])}: " if where is not None else ""
        raise DivergenceError(f"the one-step map has no value at {what}{d['message']}",
                              block=d["block"], signal=d["signal"], time=d["time"],
                              batch_index=d["row"], value=d["value"])

    def tick(self, t: float) -> int:
        """The tick of time t (s); t must lie on the sample grid."""
        k = int(round(t / self.diagram.T))
        if abs(k * self.diagram.T - t) > 1e-6 * self.diagram.T:
            raise ValueError(f"t = {t!r} s is not a multiple of T = {self.diagram.T:g} s")
        return k


def initial_state(diagram: Diagram, seed: int | None = None) -> np.ndarray:
    """The diagram's state vector x[0] after reset and initialisation with ``seed`` (default:
    the diagram's, as a run uses), shape (n_states,), ordered and labelled as in
    :func:`to_control` (``block.state[i]``)."""
    return OneStepMap(diagram, seed=seed).initial_state()[0]


def to_control(diagram: Diagram, seed: int | None = None, *, linear: bool | None = None,
               inputs=None, outputs=None, loop: str | None = None, at=0.0,
               continuous: bool = False):
    """The diagram as a discrete-time python-control system with dt = T (s); ``seed``
    (default: the diagram's, as a run uses) sets what reset draws. A hybrid diagram's is its
    sampled system (one tick includes the integration to the next); ``continuous=True``
    exports a purely continuous diagram as a continuous ``nlsys`` instead
    (:func:`blocks.analysis.continuous_export.to_continuous_control`).

    With analysis points (:mod:`.points`): ``inputs=[signal, ...], outputs=[signal, ...]``
    gives the ``StateSpace`` from additive perturbations at the inputs to the outputs, the rest
    of the loop closed; ``loop=signal`` the loop transfer there with the loop opened, signed so
    that ``control.feedback(L, 1)`` is the closed loop. Both are exact for linear diagrams and
    the linearisation about the operating point ``at`` otherwise (the run's state at ``at`` s,
    default 0, or a state vector); ``linear`` must then be True or left out.

    ``linear=False`` (default): a ``control.NonlinearIOSystem`` whose update and output
    functions run one tick of the scheduler: states ``block.state[i]`` (the diagram's state
    vector, see :func:`initial_state`), inputs the ``Inport`` blocks (``block:y[i]``), outputs
    the ``Outport`` blocks (``block:y[i]``: a subsystem's file alone is the subsystem) or,
    in a diagram without any, the recorded signals (``block:port[i]``). So
    ``control.input_output_response(sys, np.arange(n) * T, u, X0=initial_state(d))``
    reproduces ``n`` ticks of a run, and ``control.linearize`` / ``find_operating_point`` apply.

    ``linear=True``: the exact ``control.StateSpace`` of a diagram made only of linear blocks
    (Gain, Sum, Mux, Demux, UnitDelay, Differencer, Integrator, LTISystem) and sources.
    Its inputs are the Inports followed by every other source's output (Constant, Step, Sine:
    exogenous signals, labelled ``block:y[i]``), its states and outputs as above. A
    Differencer is taken once primed (its map from the second tick on; its ``primed`` flag
    stays a state with eigenvalue 0). Raises DiagramError naming a nonlinear block.

    Where a run of the diagram would stop (a non-finite value, a signal beyond its limit), the
    system's update and output functions raise the run's DivergenceError.
    """
    import control

    if continuous:
        if inputs is not None or outputs is not None or loop is not None or linear:
            raise ValueError("continuous=True exports the whole continuous diagram as an nlsys; "
                             "analysis points and linear=True give the sampled system")
        from .continuous_export import to_continuous_control

        return to_continuous_control(diagram, seed)
    if inputs is not None or outputs is not None or loop is not None:
        from . import points

        if linear is False:
            raise ValueError("analysis points give a linear system (linear=True); "
                             "to_control(diagram) is the nonlinear one")
        if loop is not None:
            if inputs is not None or outputs is not None:
                raise ValueError("give loop= or inputs= and outputs=, not both")
            return points.loop_transfer(diagram, loop, at=at, seed=seed)
        return points.between(diagram, inputs, outputs, at=at, seed=seed)
    if linear:
        return _exact_ss(diagram, seed)
    step = OneStepMap(diagram, seed=seed)
    layout = step.layout
    memo: dict = {}

    def evaluate(t, x, u):
        key = (float(t), np.asarray(x, float).tobytes(), np.asarray(u, float).tobytes())
        if memo.get("key") != key:  # python-control asks for the output, then the update
            y, x_next = step(step.tick(t), np.asarray(x, float)[None, :],
                             np.asarray(u, float)[None, :])
            step.raise_divergence()  # where a run of the diagram would stop
            memo.update(key=key, y=y[0], x=x_next[0])
        return memo

    def update(t, x, u, params):
        return evaluate(t, x, u)["x"].copy()

    def output(t, x, u, params):
        return evaluate(t, x, u)["y"].copy()

    return control.nlsys(update, output, states=layout.state_labels(),
                         inputs=layout.input_labels(), outputs=layout.output_labels(),
                         dt=diagram.T, name=diagram.name)


def _exact_ss(diagram: Diagram, seed: int | None):
    import control

    _check_exportable(diagram)
    seed = diagram_seed(diagram, seed)
    for b, blk in diagram.blocks.items():
        kind = blk.type_label()
        if kind not in LINEAR_TYPES | SOURCE_TYPES:
            raise DiagramError(f"{kind} is not a linear block, so the diagram has no exact state-"
                               f"space form; use to_control(diagram) and control.linearize",
                               block=b, location=blk.location)
    opened = _sources_as_inports(diagram)
    layout = Layout.of(opened)
    n, m = layout.n_states, layout.n_inputs
    step = OneStepMap(opened, seed=seed, batch=n + m + 2)
    base = step.initial_state()[0]
    flags = np.zeros(n, dtype=bool)
    for s, sl in layout.state_slices().items():
        if is_flag(s):
            base[sl] = 1.0
            flags[sl] = True
    # the map is linear about the base point: its columns are exact differences of unit moves
    rng = np.random.default_rng(seed)
    probe = rng.standard_normal(n + m)
    probe[:n][flags] = 0.0  # a 0/1 flag multiplies other terms: it is not a linear coordinate
    X = np.tile(base, (n + m + 2, 1))
    U = np.zeros((n + m + 2, m))
    for i in range(n):
        X[1 + i, i] += 1.0
    for j in range(m):
        U[1 + n + j, j] = 1.0
    X[-1] += probe[:n]
    U[-1] += probe[n:]
    Y, Xn = step(0, X, U)  # every block left is time-invariant: any tick will do
    step.raise_divergence(lambda row: "the unit move" if 0 < row <= n + m else "the base point"
                          if row == 0 else "the superposition probe")
    A = (Xn[1:n + 1] - Xn[0]).T
    C = (Y[1:n + 1] - Y[0]).T
    B = (Xn[n + 1:n + m + 1] - Xn[0]).T
    D = (Y[n + 1:n + m + 1] - Y[0]).T
    # superposition at a random point: a nonlinearity we did not know of would show here
    M_x = np.vstack([A, C]) if n else np.zeros((len(Y[0]), 0))
    predicted = np.concatenate([Xn[0], Y[0]]) + np.vstack([np.hstack([A, B]), np.hstack([C, D])]) @ probe
    got = np.concatenate([Xn[-1], Y[-1]])
    if not np.allclose(got, predicted, rtol=1e-9, atol=1e-9 * (1 + np.abs(M_x).max(initial=0))):
        raise DiagramError("the diagram's one-step map is not linear (superposition fails); use "
                           "to_control(diagram) and control.linearize")
    return control.ss(A, B, C, D, diagram.T, states=layout.state_labels(),
                      inputs=layout.input_labels(), outputs=layout.output_labels(),
                      name=diagram.name)


def rebuilt(diagram: Diagram, replace: dict | None = None, *, limits: bool = True,
            batch: int | None = None, seed=None) -> Diagram:
    """A copy of the diagram with some blocks replaced (name -> Block with the same ports),
    and with another ``batch`` and ``seed`` where given; the original diagram and its blocks
    are untouched."""
    replace = replace or {}
    builder = DiagramBuilder(diagram.T, name=diagram.name, source=diagram.source,
                             duration=diagram.duration,
                             seed=diagram.seed if seed is None else seed,
                             batch=diagram.batch if batch is None else batch,
                             texts=diagram.texts, overrides=diagram.overrides, spec=diagram.spec,
                             solver=diagram.solver)
    for b, blk in diagram.blocks.items():
        new = replace.get(b) or type(blk)(**block_params(blk))  # a block belongs to one diagram
        builder.add(b, new, location=blk.location, param_locations=blk.param_locations)
    for w in diagram.wires:
        builder.connect(f"{w.src_block}.{w.src_port}", f"{w.dst_block}.{w.dst_port}",
                        location=w.location)
    builder.record(*diagram.recorded)
    if limits:
        for sig, bound in diagram.limits.items():
            builder.limit(sig, bound)
    return builder.build()


def block_params(block, **changes) -> dict:
    """The block's parameter values (unset optional ones left out), with ``changes`` applied:
    ``type(block)(**block_params(block, eta=0.1))`` is a changed copy."""
    values = {name: getattr(block, name) for name in block.param_specs()}
    values.update(changes)
    return {k: v for k, v in values.items() if v is not None}


def with_params(diagram: Diagram, block: str, **changes) -> Diagram:
    """The diagram with one block's parameters changed (e.g. one η per batch row)."""
    blk = diagram.blocks[block]
    return rebuilt(diagram, {block: type(blk)(**block_params(blk, **changes))})


def _sources_as_inports(diagram: Diagram) -> Diagram:
    """A copy of the diagram in which every source (Constant, Step, Sine) is an Inport of the
    same width, so its output becomes an input of the exported system."""
    from ..library import Inport

    replace = {}
    for b, blk in diagram.blocks.items():
        if blk.type_label() in SOURCE_TYPES - {"Inport"}:
            port = next(iter(blk.output_ports))
            replace[b] = Inport(width=diagram.widths[f"{b}.{port}"])
    return rebuilt(diagram, replace, limits=False)


__all__ = ["to_control", "initial_state", "diagram_seed", "OneStepMap", "Layout", "LINEAR_TYPES", "rebuilt",
           "with_params", "block_params", "is_flag"]
