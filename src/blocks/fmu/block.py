"""The FMU block: any co-simulation or model-exchange FMU (FMI 2.0 or 3.0) inside a diagram,
via fmpy: its ports and parameters, and its tick. Reading and checking the file is
:mod:`blocks.fmu.loading`; one FMU instance per batch row, :mod:`blocks.fmu.instance`; model
exchange, :mod:`blocks.fmu.exchange`."""
from __future__ import annotations

import functools
import os
import tempfile
import weakref
import zipfile
from pathlib import Path

import numpy as np

from ..core import Block, Param, register
from ..core.errors import DivergenceError, RunTerminated
from ..core.params import REQUIRED
# FMUError (an FMU's failure while the diagram runs) is still importable from here, where it
# was defined before the instances had a module of their own
from .instance import FMUError, _Instance, _release  # noqa: F401
from .loading import (group_variables_or_error, output_dependencies, read_model_description,
                      resolve_fmu_path)
from .ports import Group, check_values, port_name
from .start_values import StartValue, start_values

OUTPUTS_STATE = "fmu_outputs"
TIME_STATE = "fmu_time"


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
        from .exchange import MODEL_EXCHANGE

        self.md, self.fmi_version, self.run_interface = read_model_description(self)
        self.exchanging = self.run_interface == MODEL_EXCHANGE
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


