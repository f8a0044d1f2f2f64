"""The model-exchange half of a hybrid diagram's FMU (:mod:`blocks.fmu.diagram`, ``kind`` ``me``
or ``both``): the importer integrates the diagram's continuous states, the FMU gives their
derivatives and runs the discrete ticks as time events.

The continuous states are those the diagram's program integrates (``program.states``: the
continuous ``LTISystem`` and ``Integrator`` blocks, whose C derivatives the compiled engine's
rk4 calls), each a Float64 output named ``block.state`` (``plant.x``; started by the model
from the diagram, initial="calculated") with its derivative ``der(block.state)``. At (t, x) the
derivatives and the outputs computed inside the integration come from the same C kernels as
an rk4 stage (``<name>_derivatives``, blocks_hybrid.c's ``hybrid_derivatives``); the outputs of
blocks with discrete state are held (zero-order hold), as between ticks of the native run.

Tick k at t = k·T is a time event. At the initial event (t = 0, after initialisation: tick
0's outputs) the FMU runs tick 0's discrete updates and asks for the next event at T; at the
event at (k + 1)·T it takes the importer's states, computes the outputs of tick k + 1 (the
native run's values there, to the importer's tolerance), runs that tick's discrete updates
and asks for the next. A tick whose signals are not finite or leave their limit ends the
simulation (terminateSimulation), naming the signal. No event indicators: the diagram's
continuous blocks are linear and have none.
"""
from __future__ import annotations

from ..core.errors import DiagramError
from .variables import Exchange, Variable, slot_macro

__all__ = ["exchange_variables", "exchange_model_c"]


def derivative_name(state: str) -> str:
    """The FMU variable of ``state``'s time derivative (``der(plant.x)``)."""
    return f"der({state})"


#: a state's unit -> its derivative's (FMI units of variables.UNITS; "1" where none fits)
_RATES = {"1": "1/s", "rad": "rad/s", "rad/s": "rad/s2", "m": "m/s", "m/s": "m/s2"}


def _per_second(unit: str) -> str:
    return _RATES.get(unit, "1")


def exchange_variables(program, fmu_unit) -> tuple[tuple[Variable, ...], Exchange]:
    """The state and derivative variables of ``program``'s continuous states (each derivative
    after its state), and the :class:`Exchange` naming them; DiagramError (one line) for a
    program without continuous states."""
    if not program.states:
        raise DiagramError(f"export-fmu: the diagram '{program.name}' has no continuous states, so "
                           f"it has no model-exchange form: export it as co-simulation (kind cs)")
    variables = []
    for port in program.states:
        unit = fmu_unit(port.unit) or "1"
        variables.append(Variable(port.name, "output", size=port.width, unit=unit,
                                  description=f"{port.doc} (a continuous state)".strip()))
        variables.append(Variable(derivative_name(port.name), "local", size=port.width,
                                  unit=_per_second(unit), description=f"d({port.name})/dt"))
    return tuple(variables), Exchange(states=tuple((p.name, derivative_name(p.name))
                                                   for p in program.states))


def exchange_model_c(program) -> str:
    """model.c's model-exchange functions (templates/fmu_me.h) for ``program``; they use
    model.c's ModelState (``m``, ``me_started``), inputs_in and diverged_why."""
    p = program.name
    T = f"{p.upper()}_T"
    n = sum(port.width for port in program.states)
    states_in, derivatives_out, at = [], [], 0
    for port in program.states:
        states_in.append(f"    memcpy(s->m.signals + {port.offset}, f + {slot_macro(port.name)}, "
                         f"{port.width} * sizeof(double));")
        derivatives_out.append(f"    memcpy(f + {slot_macro(derivative_name(port.name))}, dx + {at}, "
                               f"{port.width} * sizeof(double));")
        at += port.width
    outputs_out = "\n".join(f"    memcpy(f + {slot_macro(port.name)}, s->m.signals + {port.offset}, "
                            f"{port.width} * sizeof(double));" for port in program.outputs)
    states_out = "\n".join(f"    memcpy(f + {slot_macro(port.name)}, s->m.signals + {port.offset}, "
                           f"{port.width} * sizeof(double));" for port in program.states)
    return f"""
/* ---- model exchange (blocks.fmu.diagram_exchange): the importer integrates the continuous
   states; tick k is a time event at k T */

/* the model's continuous states (started from the diagram) into f[], where the importer's are */
static void states_out(const ModelState *s, double f[])
{{
    (void)s; (void)f;
{states_out}
}}

static void model_evaluate(ModelState *s, double f[], const int n[], double t)
{{
    double dx[{max(n, 1)}];
    (void)n;
    {p}_bind(&s->m);
    if (!s->me_started) states_out(s, f);  /* before the first event: the model's own start */
{chr(10).join(states_in)}
    inputs_in(&s->m, f);
    {p}_derivatives(&s->m, t, dx);
{chr(10).join(derivatives_out)}
{outputs_out}
}}

static int model_event_update(ModelState *s, double f[], int n[], double t, EventUpdate *e,
                              char *why, size_t len)
{{
    (void)n;
    {p}_bind(&s->m);
    if (!s->me_started) {{  /* the initial event: tick 0's outputs are in, its updates now */
        s->me_started = 1;
        {p}_discrete_update(&s->m);
    }} else if (t >= (double)(s->m.tick + 1) * {T} - 1e-9 * {T}) {{  /* tick k + 1 */
{chr(10).join("    " + line for line in states_in)}
        inputs_in(&s->m, f);
        s->m.tick += 1;
        if ({p}_outputs(&s->m)) {{
            diverged_why(&s->m, why, len);
            e->terminate = 1;
            return 0;
        }}
        {p}_discrete_update(&s->m);
    }}
    e->next_time_defined = 1;
    e->next_time = (double)(s->m.tick + 1) * {T};
    return 0;
}}

static int model_step_completed(ModelState *s, const double f[], const int n[], double t)
{{
    (void)s; (void)f; (void)n; (void)t;
    return 0;
}}
"""
