"""The block contract: ports with fixed widths, typed parameters, discrete state.

A block is a template. It declares, in :meth:`Block.setup`, its input and output ports, which
inputs each output reads at the same tick (direct feedthrough, per port pair, as in Drake) and
its discrete state. The values themselves live in a run's arrays, not in the block, so one
block can be simulated many times, reset, batched or copied.

Tick semantics (see :mod:`blocks.core.simulator`): at tick k, with t = k·T, every output is
computed in dependency order from the state x[k] and the inputs; then every state is advanced
to x[k+1]. A block only ever reads its own state and its inputs, so advancing states in place
is the same as advancing them simultaneously.

Every signal is a float64 array of shape (batch, width).

Hybrid diagrams (continuous states, see :mod:`blocks.core.continuous`): a block may declare
continuous states (:meth:`Block.add_continuous_state`) and a :meth:`Block.derivatives` that
writes their time derivative; the core integrates every continuous state of the diagram
together, as one ODE, between tick k and k + 1, after the discrete updates of tick k. Which
outputs are re-evaluated inside that integration ("live") and which are held:

- live: the outputs of a block with continuous states, and the outputs of a block *without
  discrete state* and with ``every: 1`` that read (through their feedthrough inputs) a live
  output, or whose class says they depend on time (:attr:`Block.time_varying`: Sine, Step);
- held (zero-order hold): every other output, i.e. outputs of blocks with discrete state or
  ``every`` > 1 and outputs computed from held signals only; they keep the value computed at
  tick k over [t_k, t_k+1).

A block with continuous states may also carry discrete states; over (t_k, t_k+1] its
discrete state is x[k+1] (the updates of tick k have run). Zero-crossing events
(:meth:`Block.add_event_indicators`, :meth:`Block.event_indicators`, :meth:`Block.on_event`)
and time events (:meth:`Block.next_time_event`) stop the integration where they occur.
"""
from __future__ import annotations

import zlib
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Callable, ClassVar, Iterable, Mapping, Sequence

import numpy as np

from .errors import DiagramError
from .params import (REQUIRED, Param, ParamError, PerRow, check_row_counts, count_message,
                     row_values)

ALL_INPUTS = "*"
#: attributes the Simulator sets on every block's context: no port may take one
RESERVED_NAMES = frozenset({"name", "batch", "dt", "T", "rngs", "block", "every",
                            "inputs_known_at_start"})


class _PortNameError(ValueError):
    """A port or state name that is reserved or declared twice (a ValueError, which a block
    that names ports after something else, e.g. FMU variables, may turn into its own error)."""


@dataclass
class InputPort:
    name: str
    width: int | None
    doc: str = ""
    unit: str = ""
    like: str | None = None
    initial_condition: bool = False  # read by Block.initialize at t = 0
    width_param: str | None = None   # the parameter whose value fixes the width (for errors)
    known_at_start: bool = False  # read by Block.initialize where its t = 0 value is known
    optional: bool = False  # may be left unwired: the diagram drops it (Block.drop_input)


@dataclass
class OutputPort:
    name: str
    width: int | None
    depends_on: tuple[str, ...]
    like: str | None = None
    doc: str = ""
    unit: str = ""
    compute: Callable[[float, Any], None] | None = None


@dataclass
class StateSpec:
    name: str
    width: int | None
    initial: Any = 0.0
    like: str | None = None
    doc: str = ""
    continuous: bool = False  # integrated by the diagram's solver (Block.derivatives)
    unit: str = ""


def stream_key(block_name: str) -> int:
    """The key of a block's random streams: its generators are
    ``numpy.random.default_rng([row seed, stream_key(name)])``. CRC-32 of the name, kept so
    that every stream (the NN's initial weights, and with them every pinned number of the
    reproduction) stays bit-identical; CRC-32 is not collision-free (``plumless`` and
    ``buckeroo`` share a key), so a diagram whose blocks' keys collide is refused when built
    (:meth:`Diagram <blocks.core.diagram.Diagram>`)."""
    return zlib.crc32(block_name.encode())


class RowGenerators(Sequence):
    """A block's random generators, one ``numpy.random.Generator`` per batch row, seeded by
    (the row's seed, the block's :func:`stream_key`) and made at first use: most blocks draw
    nothing, and seeding a generator costs about 20 µs, which for every block and row of a
    large batch is more than a short run costs."""

    __slots__ = ("_seeds", "_key", "_made")

    def __init__(self, seeds: Sequence[int], key: int):
        self._seeds, self._key = tuple(seeds), key
        self._made: dict[int, np.random.Generator] = {}

    def __len__(self) -> int:
        return len(self._seeds)

    def __getitem__(self, row):
        if isinstance(row, slice):
            return [self[i] for i in range(*row.indices(len(self)))]
        row = range(len(self._seeds))[row]  # negative rows, IndexError past the end
        rng = self._made.get(row)
        if rng is None:
            rng = self._made[row] = np.random.default_rng([self._seeds[row], self._key])
        return rng

    def snapshot(self) -> dict:
        """The state of every generator made so far (for :meth:`restore`)."""
        return {row: rng.bit_generator.state for row, rng in self._made.items()}

    def restore(self, snapshot: dict) -> None:
        """Undo every draw since ``snapshot``; a generator made since is set back to its fresh
        state in place, since a block may keep a reference to it."""
        for row, rng in self._made.items():
            rng.bit_generator.state = snapshot[row] if row in snapshot else np.random.default_rng(
                [self._seeds[row], self._key]).bit_generator.state


class Context:
    """Per-run, per-block namespace of array views.

    Attributes: one per input, output and state (arrays (batch, width)), plus ``name``,
    ``batch``, ``dt`` (this block's sample time, s), ``T`` (the diagram's base sample time, s),
    ``rngs``
    (:class:`RowGenerators`: one ``numpy.random.Generator`` per batch row, fresh at every
    reset).
    Blocks may store scratch arrays on it in :meth:`Block.init`, under names of their own.

    The port and state attributes of a block's context (:func:`block_context`) are the
    diagram's own signals: a block writes into them (``ctx.y[...] = ...``, ``out=ctx.y``,
    ``ctx.x += u``) and may not rebind them: ``ctx.y = ...`` would make ``y`` an array the
    diagram never reads, so the run would record zeros; it is an AttributeError naming the
    block and field and showing the right form. Input views are read-only.

    Reading an attribute costs what it costs on any object; setting one (``ctx.x += u``
    included, which assigns the same array back) runs :meth:`__setattr__`, one Python call,
    which per-tick code avoids with the ufunc's own form, ``np.add(ctx.x, u, out=ctx.x)``.
    """

    #: the port and state attributes: name -> "input", "output" or "state" (block_context)
    _fields: Mapping[str, str] = MappingProxyType({})

    def __setattr__(self, name: str, value) -> None:
        kind = self._fields.get(name)
        # an in-place operator (ctx.x += u) assigns the same array back: that is a write
        if kind is not None and value is not getattr(self, name, None):
            raise AttributeError(_refusal(self, name, kind, "rebind"))
        object.__setattr__(self, name, value)

    def __delattr__(self, name: str) -> None:
        kind = self._fields.get(name)
        if kind is not None:
            raise AttributeError(_refusal(self, name, kind, "delete"))
        object.__delattr__(self, name)

    def __repr__(self) -> str:
        names = ", ".join(k for k in vars(self) if not k.startswith("_"))
        return f"Context({names})"


def _refusal(ctx: Context, name: str, kind: str, what: str) -> str:
    """Why a block may not rebind or delete one of its context's fields, and the right form."""
    field = f"ctx.{name}"
    where = f"block '{getattr(ctx, 'name', '?')}': {kind} '{name}'"
    if kind == "input":
        return (f"{where} is a read-only view of the signal that drives it, so a block may not "
                f"{what} {field}; compute into an output, or into scratch of its own made in "
                f"init() (e.g. ctx._{name}_scaled)")
    return (f"{where} is a view into the diagram's signals, and a block may not {what} {field} "
            f"(the diagram would never see the values: the run would record zeros); write into "
            f"it instead: {field}[...] = ... (or {field} += ..., out={field})")


def block_context(fields: Mapping[str, tuple[str, np.ndarray]], **attributes: Any) -> Context:
    """A block's Context: ``fields`` (name -> (kind, (batch, width) view), kind "input",
    "output" or "state") cannot be rebound, input views are made read-only (the view given,
    not the array it looks into), and ``attributes`` (``name``, ``batch``, ...) are plain."""
    ctx = Context()
    for name, value in attributes.items():
        setattr(ctx, name, value)
    for name, (kind, view) in fields.items():
        if kind == "input":
            view.flags.writeable = False
        object.__setattr__(ctx, name, view)
    object.__setattr__(ctx, "_fields", MappingProxyType({n: k for n, (k, _) in fields.items()}))
    return ctx


class Block:
    """Base class of every block.

    Subclasses declare parameters as class attributes (:class:`Param`), override :meth:`setup`
    to declare ports and state, and implement :meth:`outputs` and, if stateful, :meth:`update`.
    """

    type_name: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    #: An external input (``Inport``): its one output holds whatever
    #: :meth:`Simulator.set_input <blocks.core.simulator.Simulator.set_input>` last wrote, so
    #: the block may not compute it (no :meth:`outputs`, no output kernels).
    external_input: ClassVar[bool] = False
    #: True if the block's kernels keep everything that lasts from tick to tick in its arena
    #: views (ports and states) and draw no random numbers, so that running ticks again from a
    #: saved arena gives the same values. The run loop may then run a chunk of ticks with one
    #: finiteness check at its end and, if that check fails or a kernel raises, restore the
    #: arena and run the chunk again tick by tick (see blocks.core.loops.SpeculativeLoop). Default False.
    replayable: ClassVar[bool] = False
    #: parameters a block of this type can be built with when some are required (``blocks list``
    #: shows its ports with them; tests build every registered type with them)
    example_params: ClassVar[dict] = {}
    #: True if the block's outputs depend on time itself (a source such as Sine or Step): in a
    #: hybrid diagram, such a block without discrete state is re-evaluated inside the
    #: integration, at the solver's times, instead of being held from the last tick.
    time_varying: ClassVar[bool] = False

    every = Param(1, kind="int", minimum=1,
                  doc="run at every n-th base sample (multirate); outputs are held in between")

    def __init__(self, **params: Any):
        self.name: str = "?"
        self._owner: str | None = None  # the diagram (builder) this instance belongs to
        self.sample_time: float | None = None
        self.location = None
        self.param_locations: dict[str, Any] = {}
        self._param_values: dict[str, Any] = {}
        self.inputs: dict[str, InputPort] = {}
        self.output_ports: dict[str, OutputPort] = {}
        self.states: dict[str, StateSpec] = {}
        self.event_indicator_count = 0
        self._given_params = dict(params)
        self.diagram_batch: int | None = None  # the diagram's batch (see _configure)

    # ------------------------------------------------------------------ declaration
    @classmethod
    def param_specs(cls) -> dict[str, Param]:
        """All parameters of this block type, own ones first, then inherited."""
        specs: dict[str, Param] = {}
        for klass in cls.__mro__:
            for key, value in vars(klass).items():
                if isinstance(value, Param) and key not in specs:
                    specs[key] = value
        return specs

    def _configure(self, name: str, location=None, param_locations: dict | None = None, *,
                   sample_time: float | None = None, batch: int | None = None) -> None:
        """Check the parameters and declare the ports. Raises DiagramError naming this block.

        ``sample_time`` is the diagram's base sample time T (s); :meth:`setup` sees this
        block's own sample time, T·every, as ``self.sample_time`` (None outside a diagram).
        ``batch`` is the diagram's batch, as ``self.diagram_batch``: a run may take another,
        so :meth:`setup` uses it only to say which of two errors comes first (a per-row count
        before the widths its rows give, :func:`~blocks.core.params.check_row_widths`)."""
        self.name = name
        self.diagram_batch = batch
        self.location = location
        self.param_locations = dict(param_locations or {})
        specs = self.param_specs()
        for key in self._given_params:
            if key not in specs:
                known = ", ".join(sorted(specs))
                raise DiagramError(f"unknown parameter for {self.type_label()}; known: {known}",
                                   block=name, param=key,
                                   location=self.param_locations.get(key, location))
        values = {}
        for key, spec in specs.items():
            if key in self._given_params:
                try:
                    values[key] = spec.coerce(self._given_params[key])
                except ParamError as exc:
                    raise DiagramError(str(exc), block=name, param=key,
                                       location=self.param_locations.get(key, location)) from None
            elif spec.required:
                raise DiagramError(f"missing required parameter ({spec.describe_type()}"
                                   f"{', ' + spec.unit if spec.unit else ''}: {spec.doc})",
                                   block=name, param=key, location=location)
            else:
                values[key] = spec.default
        self._param_values = values
        self.sample_time = None if sample_time is None else sample_time * values["every"]
        self.inputs, self.output_ports, self.states = {}, {}, {}
        self.event_indicator_count = 0
        try:
            self.setup()
        except (ParamError, _PortNameError) as exc:
            raise DiagramError(str(exc), block=name, location=location) from None
        except DiagramError as exc:
            raise exc.at(self.param_locations.get(exc.param, location)) from None

    def param_error(self, param: str, message: str) -> DiagramError:
        """A DiagramError about one of this block's parameters, located in the YAML if known."""
        return DiagramError(message, block=self.name, param=param,
                            location=self.param_locations.get(param, self.location))

    def per_row_params(self) -> dict[str, PerRow]:
        """The parameters given one value per batch row."""
        return {k: v for k, v in self._param_values.items() if isinstance(v, PerRow)}

    def check_batch(self, batch: int) -> None:
        """DiagramError naming the parameter if a per-row value count differs from ``batch``."""
        for name, values in self.per_row_params().items():
            if len(values) != batch:
                raise self.param_error(name, count_message(len(values), batch))

    def row_groups(self, names: Iterable[str]) -> list[tuple[np.ndarray | None, dict[str, Any]]]:
        """Batch rows grouped by equal values of the parameters ``names``:
        ``[(rows, {name: value})]``, where rows is an index array, or None for every row (no
        per-row value among ``names``). Blocks compute once per group, e.g. one arm model per
        distinct payload."""
        names = list(names)
        values = {k: getattr(self, k) for k in names}
        check_row_counts(self, names)
        counts = [len(v) for v in values.values() if isinstance(v, PerRow)]
        if not counts:
            return [(None, values)]
        batch = counts[0]
        columns = {k: row_values(v, batch) for k, v in values.items()}
        groups: dict[bytes, tuple[list[int], dict[str, Any]]] = {}
        for i in range(batch):
            row = {k: columns[k][i] for k in names}
            key = repr([np.asarray(row[k]).tobytes() if row[k] is not None else None
                        for k in names]).encode()
            groups.setdefault(key, ([], row))[0].append(i)
        if len(groups) == 1:
            return [(None, next(iter(groups.values()))[1])]
        return [(np.array(rows), row) for rows, row in groups.values()]

    def setup(self) -> None:
        """Declare ports and state from the parameter values (override)."""

    def _check_new_name(self, name: str) -> None:
        if name in RESERVED_NAMES or name.startswith("_"):
            raise _PortNameError(f"{type(self).__name__}: '{name}' is reserved and cannot name a port")
        if name in self.inputs or name in self.output_ports or name in self.states:
            raise _PortNameError(f"{type(self).__name__}: '{name}' is declared twice")

    def add_input(self, name: str, width: int | None = None, *, like: str | None = None,
                  doc: str = "", unit: str = "", initial_condition: bool = False,
                  width_param: str | None = None, known_at_start: bool = False,
                  optional: bool = False) -> None:
        """Declare an input port. ``width=None`` takes the width of whatever drives it;
        ``like`` names an earlier input that must have the same width (checked when built).
        ``initial_condition=True`` says :meth:`initialize` reads this input (if no input says
        so, nor ``known_at_start``, :meth:`initialize` is taken to read them all).
        ``known_at_start=True`` says :meth:`initialize` reads it if its value at t = 0 is known
        before any block initialises (nothing upstream of it has an ``initialize``): such an
        input never orders initialisations, and ``ctx.inputs_known_at_start`` names the ones
        that are known. ``width_param`` names the parameter whose value gives ``width`` (Gain's
        K), so that a driver of another width is an error naming it. ``optional=True`` lets the
        diagram leave it unwired: it then calls :meth:`drop_input` instead of refusing it."""
        self._check_new_name(name)
        if like is not None and like not in self.inputs:
            raise ValueError(f"{type(self).__name__}.{name} is 'like' unknown input '{like}'")
        self.inputs[name] = InputPort(name, _check_width(width), doc, unit, like,
                                      bool(initial_condition), width_param,
                                      bool(known_at_start), bool(optional))

    def drop_input(self, name: str) -> None:
        """Remove the optional input ``name``, which nothing drives (no output depends on it
        any more); a block that reads it elsewhere extends this to stop doing so."""
        del self.inputs[name]
        for port in self.output_ports.values():
            port.depends_on = tuple(p for p in port.depends_on if p != name)

    def missing_port_hint(self, name: str, side: str) -> str:
        """Why this block has no ``side`` ("input" or "output") port ``name``, if it knows
        (e.g. an FMU variable of a type the FMU block does not carry): the diagram's error
        for a wire to it says so. "" otherwise."""
        return ""

    def add_output(self, name: str, width: int | None = None, *,
                   depends_on: Iterable[str] | str = ALL_INPUTS, like: str | None = None,
                   doc: str = "", unit: str = "",
                   compute: Callable[[float, Any], None] | None = None) -> None:
        """Declare an output port.

        depends_on
            Inputs this output reads at the same tick (direct feedthrough). Default: all of
            them (safe); outputs computed from state only say ``depends_on=()``.
        like
            Input whose width this output takes when ``width`` is None.
        compute
            ``compute(t, ctx)`` filling just this port. Without it, :meth:`outputs` fills all
            such ports together, and they are scheduled as one unit (union of dependencies).
        """
        self._check_new_name(name)
        deps = tuple(self.inputs) if depends_on == ALL_INPUTS else tuple(depends_on)
        for dep in deps:
            if dep not in self.inputs:
                raise ValueError(f"{type(self).__name__}.{name} depends on unknown input '{dep}'")
        if width is None and like is None:
            raise ValueError(f"{type(self).__name__}.{name}: give a width or an input it is 'like'")
        self.output_ports[name] = OutputPort(name, _check_width(width), deps, like, doc, unit, compute)

    def add_state(self, name: str, width: int | None = None, *, initial: Any = 0.0,
                  like: str | None = None, doc: str = "") -> None:
        """Declare a discrete state vector. ``initial`` is a scalar, a (width,) or a (batch, width)
        array; blocks needing randomness or derived values set it in :meth:`reset` instead."""
        self._check_new_name(name)
        if width is None and like is None:
            raise ValueError(f"{type(self).__name__}.{name}: give a width or an input it is 'like'")
        self.states[name] = StateSpec(name, _check_width(width), initial, like, doc)

    def add_continuous_state(self, name: str, width: int | None = None, *, initial: Any = 0.0,
                             like: str | None = None, doc: str = "", unit: str = "") -> None:
        """Declare a continuous state vector, integrated by the diagram's solver between ticks
        from what :meth:`derivatives` writes. Like :meth:`add_state`: ``ctx.<name>`` is its
        (batch, width) view (the value at the time being evaluated), ``initial`` its value at
        t = 0 (scalar, (width,) or (batch, width); or set in :meth:`reset`); ``unit`` the
        state's unit (its derivative's is unit/s)."""
        self._check_new_name(name)
        if width is None and like is None:
            raise ValueError(f"{type(self).__name__}.{name}: give a width or an input it is 'like'")
        self.states[name] = StateSpec(name, _check_width(width), initial, like, doc,
                                      continuous=True, unit=unit)

    def add_event_indicators(self, n: int) -> None:
        """Declare ``n`` zero-crossing event indicators (:meth:`event_indicators`): the solver
        stops where one changes sign in a batch row and calls :meth:`on_event` there."""
        if isinstance(n, bool) or int(n) != n or n < 0:
            raise ValueError(f"{type(self).__name__}: the number of event indicators must be a "
                             f"non-negative integer, got {n!r}")
        self.event_indicator_count = int(n)

    @property
    def continuous_states(self) -> dict[str, StateSpec]:
        """The continuous states, by name (declared with :meth:`add_continuous_state`)."""
        return {k: s for k, s in self.states.items() if s.continuous}

    @property
    def discrete_states(self) -> dict[str, StateSpec]:
        """The discrete states, by name (declared with :meth:`add_state`)."""
        return {k: s for k, s in self.states.items() if not s.continuous}

    # ------------------------------------------------------------------ run time
    def init(self, ctx: Context) -> None:
        """Once per compiled run, after buffers exist: allocate scratch on ``ctx``."""

    def kernels(self, ctx: Context) -> tuple[list | None, list | None]:
        """Optional fast path for the run loop: ``(outputs, update)``, each a list of
        zero-argument callables run in order instead of :meth:`outputs` / :meth:`update`
        (None: use the method).

        ``functools.partial(np.subtract, ctx.u1, ctx.u2, ctx.y)`` is called by the loop with
        no Python frame at all, which is what makes small blocks cheap. They must compute
        exactly what the methods do, and must not depend on t; a part that reads the time may
        be an :class:`~blocks.core.engines.AtTime` step ``fn(t)`` instead of a list. Called
        once per compiled run, after :meth:`init`.
        """
        return None, None

    def tick_ops(self, ctx: Context) -> tuple[list | None, list | None]:
        """Optional: ``(outputs, update)``, each a list of :mod:`blocks.core.ops` operations
        on the block's views doing bit for bit what its numpy code does, or None. For loops
        that run whole ticks outside Python (the compiled engine's native loop): where
        :meth:`kernels` gives a list, the operations correspond one to one with its
        callables; where the loop calls the method, they replace that call (operations that
        read the time get the tick k, t = k·T).

        Output operations must be pure with respect to the arena and the states: they write
        their outputs only, from inputs, states and the tick, because a tick whose outputs
        trip the finiteness or limit check runs once more in Python. Called at most once per
        Simulator, after :meth:`kernels`.
        """
        return None, None

    def reset(self, ctx: Context) -> None:
        """Set the initial state x[0] (default: each state's declared ``initial``)."""
        for spec in self.states.values():
            getattr(ctx, spec.name)[...] = spec.initial

    @property
    def initializes(self) -> bool:
        """Whether :meth:`initialize` must run at t = 0 (default: the class overrides it; a
        block may say False for configurations that need no input at t = 0)."""
        return type(self).initialize is not Block.initialize

    def initialize(self, ctx: Context) -> None:
        """Optional: set x[0] from inputs (initial-condition ports, as Simulink's external IC).

        Called after every block's :meth:`reset`. Initialisers run in schedule order: one
        whose inputs are driven (directly or through feedthrough) by another initialiser's
        outputs runs after it, and just before each call the outputs upstream of its
        initial-condition inputs are computed at t = 0 from the states as they then are, so
        chained initial conditions see initialised values. Reading an input only here is not
        feedthrough. Random draws made by those upstream outputs are undone (the generators are
        restored), so the initialisation pass never shifts a noise sequence; draws made here, on
        this block's own generators, are part of its x[0].
        """

    def outputs(self, t: float, ctx: Context) -> None:
        """Write outputs at time t (s) from state x[k] and inputs, into the ``ctx`` views.

        Must be pure, as in Drake: no change to any state, and no random draws other than this
        block's own ``ctx.rngs`` for this tick's values. The scheduler may call it more than
        once at t = 0 (initialisation) and restores the generators afterwards."""

    def update(self, t: float, ctx: Context) -> None:
        """Advance every state from x[k] to x[k+1], in place in the ``ctx`` views."""

    def derivatives(self, t: float, ctx: Context, dx) -> None:
        """Write the time derivative of every continuous state at time t (s) into
        ``dx.<state>`` ((batch, width) views, units of the state per s), from ``ctx.<state>``,
        the inputs and t. Must be pure (no change to any state); called wherever the solver
        needs it, after the live outputs upstream of this block are computed at t."""

    def derivative_kernels(self, ctx: Context, dx):
        """Optional fast path for :meth:`derivatives`, as :meth:`kernels` is for the others:
        a list of zero-argument callables writing ``dx``'s views (the same object every
        evaluation passes), or an :class:`~blocks.core.engines.AtTime` step ``fn(t)`` for
        one that reads the time, or None (the solver calls the method). They must compute
        exactly what the method writes, and write every element of the views (the buffer may
        not be zeroed before them, as it is before a method). Called once per Simulator, after
        :meth:`init`."""
        return None

    def event_indicators(self, t: float, ctx: Context, out: np.ndarray) -> None:
        """Write the ``n`` event indicators (:meth:`add_event_indicators`) at time t (s) into
        ``out`` ((batch, n)); an event occurs where one changes sign. Pure, as
        :meth:`derivatives`."""

    def on_event(self, t: float, ctx: Context, rows: np.ndarray) -> None:
        """Handle an event at time t (s): a zero crossing of this block's indicators in the
        batch ``rows`` (an index array), or a time event (:meth:`next_time_event`; then every
        row). May change the continuous states of those rows in place (a bounce, an FMU's
        event update); the integration restarts from them."""

    def step_completed(self, t: float, ctx: Context):
        """For a block with continuous states, after each step of the solver that reached time
        t (s), accepted and without a zero crossing (``ctx`` holds the states there): the batch
        rows (an index array) that ask for an event at t, a step event, which then runs
        :meth:`on_event` for those rows; or None (default: none). An FMU's
        completedIntegratorStep."""
        return None

    def next_time_event(self, t: float, ctx: Context) -> float | None:
        """The earliest time > t (s) at which the integration must stop and call
        :meth:`on_event` with every row, or None (default: none)."""
        return None

    def depends_on_files(self) -> dict[str, Path]:
        """The files this block reads, by the parameter that names each: parameter -> the
        file's absolute path, resolved once when the block was built. Their contents are part
        of a run's cache key (:meth:`blocks.core.diagram.Diagram.key_material`). Default: none."""
        return {}

    # ------------------------------------------------------------------ reflection
    @classmethod
    def type_label(cls) -> str:
        return cls.type_name or cls.__name__

    def __repr__(self) -> str:
        return f"{self.type_label()}('{self.name}')"


def _check_width(width: int | None) -> int | None:
    if width is None:
        return None
    if isinstance(width, (bool, np.bool_)) or int(width) != width or width < 0:
        raise ParamError(f"port width must be a non-negative integer, got {width!r}")
    return int(width)


__all__ = ["Block", "Context", "InputPort", "OutputPort", "StateSpec", "Param", "REQUIRED",
           "ALL_INPUTS"]
