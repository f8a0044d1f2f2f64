"""A compiled diagram as a co-simulation FMU: its C program (:mod:`blocks.codegen.export_c`)
in the FMU layer every blocks FMU shares (templates/fmu_core.h, fmi2.c, fmi3.c).

The FMU's inputs are the diagram's Inport blocks, its outputs its Outport blocks (named after
them) or, without any, its recorded signals, each named after its signal (``plant.q``: an
array in FMI 3, ``plant.q[1]``… in FMI 2) with its unit where the block gives one FMI knows.
One communication step of n·T runs n ticks; any other step size is an Error. Outputs at a
communication point are those of that tick, from the inputs set for it (the FMU computes them
again when an input changes: every output is declared to depend on every input). A tick whose
signals are not finite or leave their limit ends the step with Discard, naming the signal; an
FMU with inputs checks tick 0 at the first step, from the inputs set for it, not at the end of
initialisation (where its inputs may still hold their start values). The FMU state is the whole
program's model (every signal, state and scratch array), so get/set/serialize restore a run
exactly.
"""
from __future__ import annotations

from pathlib import Path

from ..codegen.export_c import CProgram, c_program
from ..core.errors import DiagramError
from .diagram_exchange import exchange_model_c, exchange_variables
from .export import FMUModel, build_fmu
from .variables import UNITS, Layout, Variable, slot_macro

__all__ = ["diagram_model", "export_diagram_fmu", "fmu_unit"]

#: how blocks' port units are written, as FMI unit names (variables.UNITS)
_UNIT_SPELLINGS = {"rad/s²": "rad/s2", "rad/s^2": "rad/s2", "N·m": "N.m", "N m": "N.m",
                   "N·m·s/rad": "N.m.s/rad", "": "1", "-": "1"}


def fmu_unit(unit: str) -> str | None:
    """The FMI unit of a port's ``unit`` text, or None where FMI's table has none (the
    variable is then dimensionless, its unit in its description)."""
    name = _UNIT_SPELLINGS.get(unit.strip(), unit.strip())
    return name if name in UNITS else None


def _variable(port, causality: str, start=(), depends_on=()) -> Variable:
    unit = fmu_unit(port.unit)
    about = port.doc + (f" ({port.unit})" if unit is None and port.unit else "")
    return Variable(port.name, causality, size=port.width, unit=unit or "1", start=start,
                    description=about, depends_on=depends_on)


def _model_c(program: CProgram, delay_outputs: bool = False, exchange: bool = False) -> str:
    """model.c: the program's model as the FMU layer's ModelState and functions (with
    ``delay_outputs``, the outputs a communication point shows are those of the step's last
    tick, held: see :func:`diagram_model`; with ``exchange``, the model-exchange functions of
    :mod:`blocks.fmu.diagram_exchange` too, where config.h says HAS_MODEL_EXCHANGE)."""
    p = program.name
    copy_in = "\n".join(f"    memcpy(m->signals + {port.offset}, f + {slot_macro(port.name)}, "
                        f"{port.width} * sizeof(double));" for port in program.inputs)
    differ = " ||\n           ".join(
        f"memcmp(m->signals + {port.offset}, f + {slot_macro(port.name)}, {port.width} * "
        f"sizeof(double)) != 0" for port in program.inputs) or "0"
    # the outputs' values, one after the other, into f[] (and into the held copy)
    columns, at = [], 0
    for port in program.outputs:
        columns.append((port, at))
        at += port.width
    held_size = max(at, 1)
    copy_out = "\n".join(f"    memcpy(f + {slot_macro(port.name)}, s->held + {a}, {port.width} * "
                         f"sizeof(double));" for port, a in columns)
    hold = "\n".join(f"    memcpy(s->held + {a}, s->m.signals + {port.offset}, {port.width} * "
                     f"sizeof(double));" for port, a in columns)
    T = f"{p.upper()}_T"
    has_inputs = int(bool(program.inputs))
    delayed = int(bool(delay_outputs))
    about = ("the outputs of the last tick of the step just taken, held over the next: the "
             "diagram followed by a one-sample delay" if delay_outputs else
             "the outputs of the tick at the communication point")
    return f"""/* model.c of the FMU of the diagram '{p}' (blocks.fmu.diagram; the interface is
   templates/fmu_core.h): the diagram's C program ({p}.h), one tick per T = {program.T!r} s.
   Outputs shown: {about}. */
#include "{p}.h"

#define DELAY_OUTPUTS {delayed}

/* the whole program's model: every signal, state and scratch array (its jobs' pointers are
   set again by {p}_bind before each use, so a copied state works), and the outputs shown */
typedef struct {{
    {p}_model m;
    int unchecked;  /* 1: this tick's outputs came from the inputs' start values, unchecked */
    int me_started;  /* model exchange: 1 once the initial event ran tick 0's updates */
    double held[{held_size}];  /* the outputs shown, one after the other */
}} ModelState;

/* the FMU's inputs into the Inport blocks' signals */
static void inputs_in({p}_model *m, const double f[])
{{
    (void)m; (void)f;
{copy_in}
}}

#if HAS_CO_SIMULATION
static int inputs_changed(const {p}_model *m, const double f[])
{{
    (void)m; (void)f;
    return {differ};
}}

/* this tick's outputs become the ones shown */
static void hold_outputs(ModelState *s)
{{
    (void)s;
{hold}
}}

static void outputs_out(const ModelState *s, double f[])
{{
    (void)s; (void)f;
{copy_out}
}}

#endif

static void diverged_why(const {p}_model *m, char *why, size_t len)
{{
    snprintf(why, len, "the signal %s is not finite or beyond its limit at t = %.17g s",
             {p}_signal_at(m->diverged), (double)m->tick * {T});
}}

static int model_start(ModelState *s, double f[], const int n[], char *why, size_t len)
{{
    int bad;
    (void)n;
    {p}_init(&s->m);
    inputs_in(&s->m, f);
    s->unchecked = 0;
    s->me_started = 0;
    bad = {p}_outputs(&s->m);
#if HAS_CO_SIMULATION
    hold_outputs(s);  /* at t = 0: tick 0's, from the inputs' start values */
#endif
    if (bad) {{
        if ({has_inputs}) {{  /* inputs: tick 0 is checked at the first step, from the inputs
                                 set for it (an importer may set them after initialisation) */
            s->unchecked = 1;
            return 0;
        }}
        diverged_why(&s->m, why, len);
        return 1;
    }}
    return 0;
}}

#if HAS_CO_SIMULATION
/* the outputs shown: this tick's, again from the inputs where they changed (or, delayed,
   those of the last tick stepped over, which no input changes) */
static void model_outputs(ModelState *s, double f[])
{{
    if (!DELAY_OUTPUTS) {{
        {p}_bind(&s->m);
        if (inputs_changed(&s->m, f)) {{
            inputs_in(&s->m, f);
            /* a tick gone wrong is the next doStep's Discard (it checks again) */
            if ({p}_outputs(&s->m)) s->unchecked = 1;
        }}
        hold_outputs(s);
    }}
    outputs_out(s, f);
}}

static int model_step(ModelState *s, double f[], const int n[], double h, double *reached,
                      char *why, size_t len)
{{
    double samples = floor(h / {T} + 0.5);
    long k, count;
    (void)n;
    if (samples < 1.0 || samples > 1e9 || fabs(samples * {T} - h) > 1e-9 * h) {{
        snprintf(why, len, "step size %.17g s is not a whole number of samples of %.17g s (1 to "
                 "1e9 of them)", h, {T});
        return STEP_REFUSED;
    }}
    count = (long)samples;
    {p}_bind(&s->m);
    *reached = 0.0;
    if (s->unchecked || inputs_changed(&s->m, f)) {{
        inputs_in(&s->m, f);
        if ({p}_outputs(&s->m)) {{
            diverged_why(&s->m, why, len);
            return STEP_PARTIAL;
        }}
        s->unchecked = 0;
    }}
    for (k = 0; k < count; ++k) {{
        if (DELAY_OUTPUTS && k + 1 == count) hold_outputs(s);  /* the step's last tick */
        if ({p}_step(&s->m)) {{
            *reached = (double)(k + 1) * {T};
            diverged_why(&s->m, why, len);
            return STEP_PARTIAL;
        }}
    }}
    *reached = h;
    return STEP_DONE;
}}
#endif
{exchange_model_c(program) if exchange else ""}"""


KINDS = ("cs", "me", "both")


def diagram_model(diagram, name: str | None = None, *, seed=None,
                  stop_time: float | None = None, subsystem: str | None = None,
                  delay_outputs: bool = False, kind: str = "cs") -> FMUModel:
    """FMUModel of ``diagram`` (built) with ``seed`` (default the diagram's): identifier
    ``name`` (default the diagram's name), inputs its Inports, outputs its Outports (or,
    without any, its recorded signals), step T (whole multiples only), stop time the
    diagram's duration (or 100 T). ``subsystem``: the FMU of only the subsystem at that path
    (:func:`blocks.codegen.export_c.c_program`).

    ``delay_outputs``: the outputs a communication point t shows are those of the last tick
    of the step that ended there (at t − T, computed from the inputs set for that step), not
    those of the tick at t: the diagram followed by a one-sample delay on every output, so no
    output depends on an input at the same instant (none is declared to). A master that sets
    the inputs, steps and only then reads the outputs (libcosim's) then reads every tick's
    outputs, computed from that tick's inputs, one step late. At t = 0 the outputs shown are
    tick 0's from the inputs' start values.

    ``kind``: ``cs`` (co-simulation), ``me`` (model exchange: the importer integrates the
    continuous states of a hybrid diagram, the ticks are time events;
    :mod:`blocks.fmu.diagram_exchange`) or ``both``; DiagramError (one line) for ``me`` or
    ``both`` of a diagram without continuous states or with ``delay_outputs``."""
    if kind not in KINDS:
        raise DiagramError(f"export-fmu: kind must be one of {', '.join(KINDS)}, got {kind!r}")
    if kind != "cs" and delay_outputs:
        raise DiagramError("export-fmu: --delay-outputs is a co-simulation option (kind cs)")
    # model exchange alone: the importer integrates, the diagram's solver plays no part
    program = c_program(diagram, name, seed=seed, subsystem=subsystem,
                        solver="rk4" if kind == "me" else None)
    states, exchange = exchange_variables(program, fmu_unit) if kind != "cs" else ((), None)
    inputs = tuple(_variable(port, "input", tuple(float(v) for v in
                                                  program.start[port.offset:port.offset + port.width]))
                   for port in program.inputs)
    seen, outputs = {v.name for v in inputs}, []
    feeds = () if delay_outputs else tuple(v.name for v in inputs)
    for port in program.outputs:
        if port.name not in seen:
            seen.add(port.name)
            outputs.append(_variable(port, "output", depends_on=feeds))
    outputs += states
    try:  # the FMU's own C names (SLOT_...) of its variables must differ too
        Layout(inputs + tuple(outputs), 2)
    except ValueError as exc:
        raise DiagramError(f"export-fmu: {exc}; rename one of their blocks") from None
    sources = dict(program.files)
    sources["model.c"] = _model_c(program, delay_outputs, exchange is not None)
    about = (getattr(getattr(diagram, "spec", None), "description", "") or
             f"the diagram {diagram.name}")
    if subsystem is not None:
        about = f"its subsystem {subsystem.strip().strip('/')} alone, cut out of {about}"
    if delay_outputs:
        about += ", its outputs delayed by one sample"
    if exchange is not None:
        about += (", model exchange" if kind == "me" else ", co-simulation and model exchange") + \
            f" (continuous states {', '.join(p.name for p in program.states)})"
    return FMUModel(identifier=program.name, description=f"{about} (blocks diagram {diagram.name}, "
                    f"T = {program.T:g} s)", variables=inputs + tuple(outputs), sources=sources,
                    step_size=program.T,
                    stop_time=stop_time or (program.steps * program.T if program.steps else
                                            100 * program.T),
                    variable_step=False, units=program.units, exchange=exchange,
                    co_simulation=kind != "me")


def export_diagram_fmu(diagram, path: str | Path, *, fmi_version: int = 2, name: str | None = None,
                       seed=None, subsystem: str | None = None,
                       delay_outputs: bool = False, kind: str = "cs") -> Path:
    """Build the FMU of ``diagram`` (or of its ``subsystem`` at that path) at ``path`` (FMI
    ``fmi_version``, 2 or 3); ``delay_outputs`` and ``kind`` (``cs``, ``me``, ``both``): see
    :func:`diagram_model`."""
    return build_fmu(diagram_model(diagram, name, seed=seed, subsystem=subsystem,
                                   delay_outputs=delay_outputs, kind=kind), path, fmi_version)
