"""The FMU block: any co-simulation or model-exchange FMU (FMI 2.0 or 3.0) inside a diagram,
via fmpy (model exchange: :mod:`blocks.fmu.exchange`)."""
from __future__ import annotations

import collections
import functools
import os
import shutil
import tempfile
import weakref
import zipfile
from pathlib import Path

import numpy as np

from ..core import Block, Param, register
from ..core.errors import BlocksError, DiagramError, DivergenceError, RunTerminated
from ..core.params import REQUIRED
from .ports import Group, check_values, group_variables, port_name
from .start_values import StartValue, start_values

OUTPUTS_STATE = "fmu_outputs"
TIME_STATE = "fmu_time"
DISCARD, ERROR = 2, 3
FMI2_LAST_SUCCESSFUL_TIME, FMI2_TERMINATED = 2, 3  # fmi2StatusKind


class FMUError(BlocksError):
    """An FMU returned Error or Fatal while the diagram ran (the message has its log)."""


def resolve_fmu_path(path: str, diagram_file: str | None) -> Path:
    """A relative ``path`` is relative to the folder of the diagram file that gives it (never
    searched for elsewhere: the FMU's binary runs in this process); an absolute one, or one
    from Python code or ``--set`` (no diagram file), is used as it is."""
    p = Path(path).expanduser()
    if p.is_absolute() or diagram_file is None or not Path(diagram_file).is_file():
        return p
    return Path(diagram_file).resolve().parent / p


@register
class FMU(Block):
    """Any co-simulation FMU (FMI 2.0 or 3.0) as a block, stepped at the block's sample time.

    Ports are read from the model description, with their units: every input and output of
    the FMU (scalars ``x[1]``..``x[n]`` and FMI 3 arrays become one port ``x`` of width n;
    array sizes set by structural parameters are taken at their start values) of type
    Real/Float64 or Integer/Int32. Variables of other types keep their start values; a wire
    to one is a DiagramError naming its type. An input left unwired is never set: it keeps
    its start value (FMI allows it), and an output that depends on it depends on nothing.
    Every other parameter given to the block sets an FMU parameter of that name (a number for
    all elements, or one per element); ``{input: PORT}`` instead binds it to a new input port
    PORT, read once at t = 0 and set before the FMU leaves initialisation mode (how PumaPlant
    starts on the trajectory through q_init / qd_init). ``start: {name: value}`` sets the
    start value of any variable FMI lets an importer set (a state with initial exact or
    approx, a parameter, an input), as fmpy's ``start_values``.

    At t = 0 the inputs whose values do not come from the FMU's own outputs are set before
    exitInitializationMode, as fmpy does. Tick k: an output that depends on the state only is
    the FMU's output after the last doStep; an output the model description declares
    dependent on inputs (direct feedthrough) is read after setting those inputs to u[k]; the
    update sets the inputs u[k] and calls doStep(t_k, dt). With batch > 1 there is one FMU
    instance per batch row. A Discard stops the run with a DivergenceError naming the block, the
    time and the FMU's log message (in a batch, only that row stops: it becomes NaN and the
    simulator freezes it); an Error stops it with a SimulationError naming the same. An FMU that
    ends the simulation (FMI 3 terminateSimulation, FMI 2 Discard with fmi2Terminated) ends the
    run normally (status ``terminated``, with the time and the FMU's message): its outputs at
    the time it ended are the last tick, as fmpy records them; in a batch only that row ends
    and is frozen there, the run ends with the last row.

    Model exchange (``interface: model_exchange``, or ``auto`` for an FMU without
    co-simulation): the FMU's continuous states are a continuous state of the block
    (``fmu_states``), integrated by the diagram's solver with the rest of the diagram; its
    outputs are evaluated wherever the solver needs them (from the time, the states and the
    inputs there). State events (its event indicators' sign changes, located by the solver),
    its time events and its step events (completedIntegratorStep after each accepted solver
    step) run its event update (fmi2NewDiscreteStates / fmi3UpdateDiscreteStates until it
    needs no more), whose changed states the integration restarts from. An FMU that ends the
    simulation there ends its row at the tick before (the others integrate on), as above.
    """

    type_name = "FMU"
    summary = ("any co-simulation or model-exchange FMU (FMI 2.0 or 3.0): ports and units from "
               "its model description")
    path = Param(REQUIRED, kind="str", doc="the .fmu file; relative: to the folder of the diagram "
                                           "file that gives it")
    interface = Param("auto", kind="choice", choices=("auto", "co_simulation", "model_exchange"),
                      doc="the FMU's interface to run: auto is co-simulation where the FMU has it, "
                          "else model exchange (its states integrated by the diagram's solver)")
    open_params = True  # FMU parameters are block parameters, checked against the FMU

    # ------------------------------------------------------------------ configuration
    def _configure(self, name, location=None, param_locations=None, **kwargs):
        own = set(self.param_specs())
        given = self._given_params
        # 'start' ({name: value}) is open too: a YAML mapping, which a Param cannot take
        self.start_given = given.get("start")
        self.fmu_values = {k: v for k, v in given.items() if k not in own and k != "start"}
        self._given_params = {k: v for k, v in given.items() if k in own}
        try:
            super()._configure(name, location, param_locations, **kwargs)
        finally:
            self._given_params = given

    def setup(self):
        # a path from the diagram file is relative to it; one from --set, to the working folder
        where = self.param_locations.get("path", self.location)
        diagram_file = None if where is None or (where.file or "").startswith("--set") else where.file
        # resolved once, here: absolute, so the run, its cache key and a sweep's workers (in
        # whatever folder) all read this one file
        self.fmu_path = Path(os.path.abspath(resolve_fmu_path(self.path, diagram_file)))
        self._read_model_description()
        self.groups, self.uncarried = group_variables_or_error(self)
        self.inputs_fmu = [g for g in self.groups.values() if g.causality == "input"]
        self.outputs_fmu = [g for g in self.groups.values() if g.causality == "output"]
        self.feeds = output_dependencies(self.md, self.groups)
        # outputs that depend on the state only are read after each doStep and held
        self.held_outputs = [g for g in self.outputs_fmu if not self.feeds[g.name]]
        params = {g.name: g for g in self.groups.values() if g.causality == "parameter"}
        self.fixed: list[tuple[Group, list[float]]] = []
        self.bound: list[tuple[Group, str]] = []
        for key, value in self.fmu_values.items():
            group = params.get(key)
            if group is None and key in self.uncarried:
                raise self.param_error(key, f"{self.fmu_path.name}: {self.uncarried[key]}")
            if group is None:
                known = ", ".join(sorted(params)) or "none"
                raise self.param_error(key, f"{self.fmu_path.name} has no parameter '{key}'; its parameters: {known}")
            if isinstance(value, dict):
                if set(value) != {"input"} or not isinstance(value["input"], str):
                    raise self.param_error(key, "write a number, a list, or {input: PORT} to read it "
                                                "from input PORT at t = 0")
                self.bound.append((group, value["input"]))
                continue
            try:
                values = check_values(key, value.tolist() if isinstance(value, np.ndarray) else value,
                                      group.width, integer="Int32" if group.type == "int" else None)
            except ValueError as exc:
                raise self.param_error(key, str(exc)) from None
            self.fixed.append((group, values))
        self.starts = self._start_values()
        try:
            self._declare_ports()
        except ValueError as exc:  # an FMU variable named like a reserved word or another port
            raise self.param_error("path", f"{self.fmu_path.name}: {exc}") from None
        if self.exchanging:
            self._declare_exchange()
        self.state_name = next(iter(self.states), None)

    def _start_values(self) -> list[StartValue]:
        given = self.start_given if self.start_given is not None else {}
        if not isinstance(given, dict):
            raise self.param_error("start", "write {name: value, ...}: FMU variables and their start values")
        twice = sorted(set(given) & set(self.fmu_values))
        if twice:
            raise self.param_error("start", f"'{twice[0]}' is given as a block parameter too; give it once")
        try:
            return start_values(self.md, given, self.fmi_version)
        except ValueError as exc:
            raise self.param_error("start", f"{self.fmu_path.name}: {exc}") from None

    def _declare_ports(self):
        for g in self.inputs_fmu:
            self.add_input(port_name(g.name), g.width, unit=g.unit, doc=g.description,
                           known_at_start=True, optional=True)
        for group, port in self.bound:
            self.add_input(port, group.width, unit=group.unit, initial_condition=True,
                           doc=f"FMU parameter {group.name}, read once at t = 0")
        if self.exchanging:  # outputs computed wherever the solver needs them
            for g in self.outputs_fmu:
                self.add_output(port_name(g.name), g.width, unit=g.unit, doc=g.description,
                                depends_on=[port_name(i) for i in self.feeds[g.name]],
                                compute=functools.partial(self._feedthrough, g) if self.feeds[g.name] else None)
            return
        offset = 0
        self.output_slices = []
        for g in self.outputs_fmu:
            if self.feeds[g.name]:  # direct feedthrough: set those inputs, then read it
                self.add_output(port_name(g.name), g.width, unit=g.unit, doc=g.description,
                                depends_on=[port_name(i) for i in self.feeds[g.name]],
                                compute=functools.partial(self._feedthrough, g))
                continue
            self.add_output(port_name(g.name), g.width, depends_on=(), unit=g.unit, doc=g.description)
            self.output_slices.append((port_name(g.name), slice(offset, offset + g.width)))
            offset += g.width
        if offset:
            self.add_state(OUTPUTS_STATE if OUTPUTS_STATE not in self.groups else OUTPUTS_STATE + "_",
                           offset, doc="the FMU's outputs after the last doStep")
        else:  # the FMU is stepped in update(), which a block without a state does not get
            self.add_state(TIME_STATE if TIME_STATE not in self.groups else TIME_STATE + "_", 1,
                           doc="the time the FMU has reached, s")

    def _declare_exchange(self):
        """Model exchange: the FMU's states as one continuous state; its event indicators."""
        from .exchange import STATES, ModelExchange, state_count

        try:
            self.n_states = state_count(self.md)
        except ValueError as exc:
            raise self.param_error("path", f"{self.fmu_path.name}: {exc}") from None
        if self.n_states == 0:
            raise self.param_error("path", f"{self.fmu_path.name} has no continuous states; the FMU "
                                           "block runs model-exchange FMUs with at least one")
        if STATES in self.groups:
            raise self.param_error("path", f"{self.fmu_path.name}: a variable is named '{STATES}', "
                                           "the name of the block's continuous state")
        self.add_continuous_state(STATES, self.n_states, doc="the FMU's continuous states, in its order")
        self.n_indicators = int(self.md.numberOfEventIndicators or 0)
        if self.n_indicators:
            self.add_event_indicators(self.n_indicators)
        self.exchange = ModelExchange(self)

    def _read_model_description(self):
        from fmpy import read_model_description

        path = self.fmu_path
        if not path.is_file():
            from .kinds import build_command
            command = build_command(path.name)
            hint = f"; build it with `{command}` (in the project folder)" if command else ""
            raise self.param_error("path", f"no FMU file {path}{hint}")
        try:
            self.md = read_model_description(str(path), validate=False)
        except Exception as exc:  # not a zip, no/invalid modelDescription.xml, ...
            raise self.param_error("path", f"cannot read the FMU {path}: {type(exc).__name__}: "
                                           f"{' '.join(str(exc).split())[:300]}") from None
        from .exchange import MODEL_EXCHANGE, choose_interface, unsupported

        self.fmi_version = int(str(self.md.fmiVersion)[0])
        if self.fmi_version not in (2, 3):
            raise self.param_error("path", f"{path.name} is FMI {self.md.fmiVersion}; the FMU block runs FMI 2 and 3")
        try:
            self.run_interface = choose_interface(self.md, self.interface, path.name)
        except ValueError as exc:
            raise self.param_error("interface" if self.interface != "auto" else "path", str(exc)) from None
        self.exchanging = self.run_interface == MODEL_EXCHANGE
        if self.exchanging and unsupported(self.md, path.name):
            raise self.param_error("path", unsupported(self.md, path.name))
        import fmpy

        identifier = (self.md.modelExchange if self.exchanging else self.md.coSimulation).modelIdentifier
        with zipfile.ZipFile(path) as z:
            platforms = sorted({n.split("/")[1] for n in z.namelist()
                                if n.startswith("binaries/") and n.count("/") == 2 and Path(n).stem == identifier})
        if not platforms:
            raise self.param_error("path", f"{path.name} has no binary {identifier} for any platform")
        here = fmpy.platform if self.fmi_version == 2 else fmpy.platform_tuple
        if here not in platforms:
            raise self.param_error("path", f"{path.name} has no binary {identifier} for this platform "
                                           f"({here}); it has: {', '.join(platforms)}")

    # ------------------------------------------------------------------ run time
    def init(self, ctx):
        # a block in a subsystem is named 'sub/f': its '/' would name a folder that does not exist
        folder = tempfile.mkdtemp(prefix=f"blocks-fmu-{self.name.replace('/', '_')}-")
        ctx.fmus = []
        # registered before anything can fail, and run at once if something does
        release = weakref.finalize(ctx, _release, ctx.fmus, folder)
        try:
            with zipfile.ZipFile(self.fmu_path) as z:
                z.extractall(folder)
            for row in range(ctx.batch):
                if self.exchanging:
                    from .exchange import ExchangeInstance

                    ctx.fmus.append(ExchangeInstance(self, folder, f"{self.name}[{row}]", self.n_states,
                                                     self.n_indicators))
                else:
                    ctx.fmus.append(_Instance(self, folder, f"{self.name}[{row}]"))
        except BaseException:
            release()
            raise
        ctx.fmu_started = False

    def reset(self, ctx):
        for fmu in ctx.fmus:
            fmu.start(self.fixed, self.starts)
        if not self.initializes:
            self._leave_initialisation(ctx)
        else:
            getattr(ctx, self.state_name)[...] = 0.0  # until initialize() has the t = 0 inputs

    @property
    def initializes(self) -> bool:
        """Bound parameters and inputs are set at t = 0, before initialisation mode ends."""
        return bool(self.bound or self.inputs_fmu)

    def initialize(self, ctx):
        # the inputs whose t = 0 values do not come from this FMU's own outputs, as fmpy sets
        # its inputs at the start time before exitInitializationMode
        known = set(getattr(ctx, "inputs_known_at_start", ()))
        for row, fmu in enumerate(ctx.fmus):
            for g in self.inputs_fmu:
                if port_name(g.name) in known:
                    fmu.set(g, getattr(ctx, port_name(g.name))[row])
            for group, port in self.bound:
                values = getattr(ctx, port)[row]
                if group.type == "int":  # whole numbers in range, as a value in the file must be
                    try:
                        check_values(group.name, values.tolist(), group.width, integer="Int32")
                    except ValueError as exc:
                        raise self.param_error(group.name, f"input '{port}' at t = 0 (batch row "
                                                           f"{row}): {exc}") from None
                fmu.set(group, values)
        self._leave_initialisation(ctx)

    def _leave_initialisation(self, ctx):
        if self.exchanging:
            self.exchange.leave_initialisation(ctx)
            return
        for row, fmu in enumerate(ctx.fmus):
            fmu.exit_initialisation()
            if self.held_outputs:
                fmu.read_outputs(getattr(ctx, self.state_name)[row])

    def _feedthrough(self, group: Group, t, ctx):
        """An output with direct feedthrough at t_k: the inputs it depends on, u[k], are set,
        then it is read (before initialisation has ended: 0, a value for nobody)."""
        if self.exchanging:
            self.exchange.outputs(t, ctx, [group])
            return
        out = getattr(ctx, port_name(group.name))
        inputs = [g for g in self.inputs_fmu if g.name in self.feeds[group.name]]
        for row, fmu in enumerate(ctx.fmus):
            if not fmu.stepping:
                out[row] = 0.0
            elif fmu.discarded:
                out[row] = np.nan  # frozen by the simulator, as the held outputs
            else:
                if fmu.ended is None:  # the last inputs stay set after the FMU ended
                    for g in inputs:
                        fmu.set(g, getattr(ctx, port_name(g.name))[row])
                out[row] = fmu.read(group)

    def outputs(self, t, ctx):
        if self.exchanging:
            self.exchange.outputs(t, ctx, self.held_outputs)
            return
        held = getattr(ctx, self.state_name)
        for port, cols in self.output_slices:
            getattr(ctx, port)[...] = held[:, cols]

    def update(self, t, ctx):
        held = getattr(ctx, self.state_name)
        ending = []  # (row, message, time) of the rows whose FMU ended the simulation
        for row, fmu in enumerate(ctx.fmus):
            if fmu.discarded:
                continue
            if fmu.ended is not None:  # it ended at t: its outputs there were this tick's
                ending.append((row, *fmu.ended))
                fmu.discarded = True
                continue
            for g in self.inputs_fmu:
                fmu.set(g, getattr(ctx, port_name(g.name))[row])
            try:
                reached = fmu.step(t, ctx.dt, row)
            except DivergenceError:
                if ctx.batch == 1:
                    raise
                # the other rows go on: a NaN state makes the simulator freeze this row only
                fmu.discarded = True
                held[row] = np.nan
                continue
            if self.held_outputs:
                fmu.read_outputs(held[row])
            else:
                held[row] = reached
            if fmu.ended is not None and not np.isclose(reached, t + ctx.dt, rtol=1e-9, atol=0.0):
                ending.append((row, *fmu.ended))  # between two ticks: tick k is its last
                fmu.discarded = True
        if ending:
            # an FMU that ended at t + dt is seen there (its outputs are the next tick's) and
            # ends the run in the next update, as fmpy records the time it terminated at
            row, message, when = ending[0]
            raise RunTerminated(f"terminated at t = {when:.6g} s: {message}", block=self.name,
                                time=when, rows=[r for r, _, _ in ending])

    # model exchange (blocks.fmu.exchange): the continuous-state methods of the diagram's solver
    def derivatives(self, t, ctx, dx):
        self.exchange.derivatives(t, ctx, dx)

    def event_indicators(self, t, ctx, out):
        self.exchange.event_indicators(t, ctx, out)

    def on_event(self, t, ctx, rows):
        self.exchange.on_event(t, ctx, rows)

    def next_time_event(self, t, ctx):
        return self.exchange.next_time_event(t, ctx) if self.exchanging else None

    def step_completed(self, t, ctx):
        return self.exchange.step_completed(t, ctx) if self.exchanging else None

    def depends_on_files(self) -> dict[str, Path]:
        return {"path": self.fmu_path}

    def drop_input(self, name: str) -> None:
        # an FMU input nobody drives is never set: it keeps its start value, as FMI allows
        super().drop_input(name)
        self.inputs_fmu = [g for g in self.inputs_fmu if port_name(g.name) != name]

    def missing_port_hint(self, name: str, side: str) -> str:
        what = self.uncarried.get(name, "") if hasattr(self, "uncarried") else ""
        return f"{self.fmu_path.name}: {what}" if what.startswith(side) else ""

    def __repr__(self):
        return f"FMU('{self.name}', {getattr(self, 'fmu_path', self._given_params.get('path'))})"


def output_dependencies(md, groups: dict[str, Group]) -> dict[str, tuple[str, ...]]:
    """Output group -> the input groups it depends on within a step (direct feedthrough), from
    ModelStructure: FMI 2 <Outputs><Unknown dependencies>, FMI 3 <Output dependencies>. An
    output whose dependencies attribute is absent depends on every input (FMI 2 §3.4.8, FMI 3
    §2.4.8: no attribute means all knowns); dependencies="" declares none."""
    group_of = {}
    for g in groups.values():
        for v in md.modelVariables:
            if v.name == g.name or (v.name.startswith(g.name + "[") and v.name.endswith("]")):
                group_of[v.name] = g
    inputs = tuple(g.name for g in groups.values() if g.causality == "input")
    listed = {u.variable.name: u.dependencies for u in md.outputs}
    feeds: dict[str, set[str]] = {g.name: set() for g in groups.values() if g.causality == "output"}
    for name, group in group_of.items():
        if group.causality != "output":
            continue
        deps = listed.get(name)
        if deps is None:  # absent (or the output not listed): it depends on all inputs
            feeds[group.name].update(inputs)
        else:
            feeds[group.name].update(group_of[v.name].name for v in deps
                                     if v.name in group_of and group_of[v.name].causality == "input")
    return {name: tuple(i for i in inputs if i in deps) for name, deps in feeds.items()}


def group_variables_or_error(block: FMU) -> tuple[dict[str, Group], dict[str, str]]:
    try:
        return group_variables(block.md)
    except ValueError as exc:
        raise block.param_error("path", f"{block.fmu_path.name}: {exc}") from None


def _release(fmus, folder):
    for fmu in fmus:
        fmu.free()
    shutil.rmtree(folder, ignore_errors=True)


class _Instance:
    """One FMU instance (one batch row) and the last messages it logged."""

    def __init__(self, block: FMU, folder: str, name: str):
        from fmpy.fmi2 import FMU2Model, FMU2Slave
        from fmpy.fmi3 import FMU3Model, FMU3Slave

        self.block, self.name = block, name
        self.log = collections.deque(maxlen=8)
        md = block.md
        exchanging = getattr(block, "exchanging", False)
        cls = {(2, False): FMU2Slave, (3, False): FMU3Slave, (2, True): FMU2Model,
               (3, True): FMU3Model}[(block.fmi_version, exchanging)]
        interface = md.modelExchange if exchanging else md.coSimulation
        self.v3 = block.fmi_version == 3
        self.initialised = False
        self.discarded = False  # this row's FMU discarded a step or ended: not stepped again
        self.ended = None  # (message, time) once the FMU has ended the simulation
        self.live = False
        try:
            # loads the binary: a corrupt one fails here, and fmpy then leaves the working
            # folder in the FMU's binaries/ (it changes there to load), which is removed
            cwd = os.getcwd()
            try:
                self.slave = cls(guid=md.guid, unzipDirectory=folder,
                                 modelIdentifier=interface.modelIdentifier, instanceName=name)
            finally:
                os.chdir(cwd)
            if self.v3:
                self.slave.instantiate(loggingOn=True, logMessage=self._on_log3)
            else:
                from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, calloc, free)

                cb = fmi2CallbackFunctions()
                cb.logger = fmi2CallbackLoggerTYPE(self._on_log2)
                cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
                cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
                self._callbacks = cb  # kept alive as long as the instance
                self.slave.instantiate(callbacks=cb, loggingOn=True)
        except Exception as exc:
            raise DiagramError(f"cannot instantiate {block.fmu_path.name}: {exc}{self._last_log()}",
                               block=block.name, location=block.location) from None
        self.live = True
        # Real and Integer outputs are read with one get call per type, into their columns
        self.stepping = False  # initialisation has ended: doStep may be called
        self.out_reads = []
        for kind in ("float", "int"):
            refs, columns, offset = [], [], 0
            for g in block.held_outputs:
                if g.type == kind:
                    refs += g.refs
                    columns += range(offset, offset + g.width)
                offset += g.width
            if refs:
                self.out_reads.append((kind, refs, np.array(columns)))

    def _on_log2(self, env, instance, status, category, message):
        self.log.append((status, (message or b"").decode(errors="replace").replace("%%", "%")))

    def _on_log3(self, env, status, category, message):
        self.log.append((status, (message or b"").decode(errors="replace")))

    def _last_log(self) -> str:
        return f" (FMU log: {self.log[-1][1]})" if self.log else ""

    def _fail(self, what: str, exc: Exception) -> DiagramError:
        log = "" if isinstance(exc, FMUError) else self._last_log()  # an FMUError has it already
        return DiagramError(f"{self.block.fmu_path.name}: {what} failed: {exc}{log}",
                            block=self.block.name, location=self.block.location)

    def start(self, fixed, starts=()):
        """From any state back to initialisation mode with the diagram's start and parameter
        values (start values in the state fmpy sets them in: before or after entering it)."""
        s = self.slave
        self.discarded = False
        self.ended = None
        self.stepping = False
        try:
            if self.initialised:
                s.reset()
            if not self.v3:
                s.setupExperiment(startTime=0.0)
            for value in starts:
                if value.instantiated:
                    self.set_start(value)
            if self.v3:
                s.enterInitializationMode(startTime=0.0)
            else:
                s.enterInitializationMode()
            for value in starts:
                if not value.instantiated:
                    self.set_start(value)
            for group, values in fixed:
                self.set(group, values)
        except DiagramError:
            raise
        except Exception as exc:
            raise self._fail("initialisation", exc) from None
        self.initialised = True

    def set(self, group: Group, values):
        s = self.slave
        try:
            if group.type == "int":
                ints = [int(round(float(v))) for v in np.ravel(values)]
                (s.setInt32 if self.v3 else s.setInteger)(group.refs, ints)
            else:
                (s.setFloat64 if self.v3 else s.setReal)(group.refs, [float(v) for v in np.ravel(values)])
        except Exception as exc:
            raise FMUError(f"{self.block.fmu_path.name} rejected {group.name} = "
                           f"{np.ravel(values).tolist()}: {exc}{self._last_log()}") from None

    def set_start(self, value: StartValue):
        try:
            getattr(self.slave, "set" + value.setter)([value.ref], list(value.values))
        except Exception as exc:
            raise FMUError(f"{self.block.fmu_path.name} rejected the start value {value.name} = "
                           f"{list(value.values)}: {exc}{self._last_log()}") from None

    def exit_initialisation(self):
        try:
            self.slave.exitInitializationMode()
        except Exception as exc:
            raise self._fail("exitInitializationMode", exc) from None
        self.stepping = True

    def _get(self, kind: str, refs: list[int], n: int) -> list:
        """n values of the variables ``refs`` (FMI 3: arrays of n elements in all) of ``kind``."""
        s = self.slave
        if kind == "int":
            return s.getInt32(refs, nValues=n) if self.v3 else s.getInteger(refs)
        return s.getFloat64(refs, nValues=n) if self.v3 else s.getReal(refs)

    def read(self, group: Group) -> list:
        """The values of one output group now (FMI get)."""
        try:
            return self._get(group.type, group.refs, group.width)
        except Exception as exc:
            raise FMUError(f"{self.block.fmu_path.name}: reading {group.name} failed: {exc}"
                           f"{self._last_log()}") from None

    def read_outputs(self, out: np.ndarray):
        for kind, refs, columns in self.out_reads:
            out[columns] = self._get(kind, refs, len(columns))

    def step(self, t: float, dt: float, row: int) -> float:
        """doStep from t over dt s; returns the time reached. An FMU that ends the simulation
        (FMI 3 terminateSimulation, FMI 2 Discard with fmi2Terminated) sets ``ended``."""
        from fmpy.fmi1 import FMICallException

        what = f"block '{self.block.name}': {self.block.fmu_path.name} (batch row {row})"
        try:
            if self.v3:
                _, terminate, _, reached = self.slave.doStep(currentCommunicationPoint=t,
                                                             communicationStepSize=dt)
                if terminate:
                    self._end(what, reached)
                return reached if terminate else t + dt
            self.slave.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
            return t + dt
        except FMICallException as exc:
            log = self.log[-1][1] if self.log else "no message"
            if exc.status == DISCARD and not self.v3 and self._fmi2_terminated():
                reached = self.slave.getRealStatus(FMI2_LAST_SUCCESSFUL_TIME)
                self._end(what, reached)
                return reached
            if exc.status == DISCARD:
                raise DivergenceError(
                    f"diverged at t = {t:.6g} s: {what} discarded the step to {t + dt:.6g} s: {log}",
                    block=self.block.name, signal=f"{self.block.name}.{self.block.state_name}",
                    time=t, batch_index=row, value=float("nan")) from None
            raise FMUError(f"{what} returned {'Fatal' if exc.status > ERROR else 'Error'} "
                           f"from doStep: {log}") from None

    def _fmi2_terminated(self) -> bool:
        try:
            return bool(self.slave.getBooleanStatus(FMI2_TERMINATED))
        except Exception:  # noqa: BLE001 - an FMU without the status has not terminated
            return False

    def _end(self, what: str, reached: float) -> None:
        log = self.log[-1][1] if self.log else "no message"
        self.ended = (f"{what} ended the simulation: {log}", float(reached))

    def free(self):
        if self.live:
            self.live = False
            try:
                self.slave.freeInstance()
            except Exception:  # noqa: BLE001 - releasing at exit must never raise
                pass
