"""The header of an exported C program (:mod:`blocks.codegen.export_c`): its model struct, the
functions it declares, and the documentation of its inputs, outputs, signals and parameters."""
from __future__ import annotations

import textwrap

import numpy as np

from .c_text import c_double, comment, signal_macro

def port_lines(prefix: str, ports, what: str) -> list[str]:
    """The documentation lines of inputs or outputs, for the header's comment."""
    lines = []
    for p in ports:
        unit = f", {p.unit}" if p.unit else ""
        doc = f": {p.doc}" if p.doc else ""
        lines.append(comment(f"   {signal_macro(prefix, p.name)} = {p.offset}: {what} {p.name}, "
                              f"{p.width} value{'s' if p.width > 1 else ''}{unit}{doc}"))
    return lines


def parameter_lines(diagram) -> list[str]:
    """One comment line per block: its type and the parameters the diagram gives it."""
    lines = []
    for bname, blk in diagram.blocks.items():
        params = getattr(blk, "_param_values", None) or {}
        given = []
        for key, value in params.items():
            spec = getattr(type(blk), key, None)
            unit = getattr(spec, "unit", "") if spec is not None else ""
            text = np.array2string(np.asarray(value), separator=", ", threshold=12) \
                if not isinstance(value, str) else repr(value)
            given.append(f"{key} = {' '.join(text.split())}{' ' + unit if unit else ''}")
        label = blk.type_label() if hasattr(blk, "type_label") else type(blk).__name__
        lines.append(comment(f"   {bname}: {label}" + (f"; {'; '.join(given)}" if given else "")))
    return lines


def usage(prefix: str) -> str:
    """The header's example of a run, its comments aligned."""
    rows = [(f"{prefix}_model m;", ""),
            (f"{prefix}_init(&m);", "the state at t = 0, and the outputs of tick 0"),
            (f"m.signals[{prefix.upper()}_<INPUT> + i] = ...;", "set the inputs of tick k"),
            (f"{prefix}_outputs(&m);", "the outputs of tick k again, after new inputs"),
            (f"{prefix}_step(&m);", "the updates of tick k, then the outputs of k + 1"),
            ("", "(nonzero: they diverged, see m.diverged)")]
    width = max(len(code) for code, _ in rows) + 4
    return "\n".join(f"       {code:{width}s}{about}".rstrip() for code, about in rows)


def _integration_line(plan) -> str:
    """For a hybrid plan, the header's sentence on the integration that ends every tick."""
    integ = getattr(plan, "integration", None)
    if integ is None:
        return ""
    states = ", ".join(f"{b}.{s}" for b, s, *_ in integ.states)
    return "\n" + textwrap.fill(comment(f"The updates end with the integration of the continuous states ({states}) "
                   f"from kT to (k+1)T: {integ.solver.substeps} classical rk4 step"
                   f"{'s' if integ.solver.substeps > 1 else ''} (hybrid_rk4 in blocks_hybrid.c), the "
                   f"outputs that depend on them recomputed at every stage."), 96, initial_indent="   ",
                                subsequent_indent="   ")


def _exchange_declarations(prefix: str, states) -> str:
    """A hybrid program's model-exchange functions, documented."""
    if not states:
        return ""
    packed = ", ".join(f"{p.name} ({p.width})" for p in states)
    n = sum(p.width for p in states)
    return f"""/* model exchange (an importer integrating the continuous states itself): the updates of tick
   m->tick without the integration, for the tick's time event */
void {prefix}_discrete_update({prefix}_model *m);
/* the time derivatives at t (s) of the continuous states signals holds, into dx[{n}]: {packed},
   in that order; the outputs computed inside the integration are recomputed at t */
void {prefix}_derivatives({prefix}_model *m, double t, double *dx);
"""


def header_text(prefix, diagram, plan, signals, inputs, outputs, width, writer, libraries,
                states=()) -> str:
    """The text of ``<prefix>.h``: the model struct (``writer``'s job fields), the functions,
    the macros of every signal and input, and the documentation of ports and parameters."""
    guard = f"{prefix.upper()}_H"
    # Outport outputs are named after their blocks, recorded signals 'block.port'
    output_kind = ("Outport blocks" if any(p.name in diagram.blocks for p in outputs) else
                   "recorded signals")
    units = " ".join([f"{prefix}.c"] + [f for lib in libraries for f in lib.compile_files])
    job_fields = "\n".join(f"    {writer.declaration(type(r.obj), r.name)};" for r in writer.jobs)
    data_fields = "\n".join(f"    {r.c_type} {r.name}[{r.obj.size}];  /* scratch and state of "
                            f"a kernel */" for r in writer.data if r.kind == "state")
    signal_lines = [f"#define {signal_macro(prefix, s)} {a}  /* {s}: {w} value{'s' if w > 1 else ''} */"
                    for s, (a, w) in signals.items()]
    signal_lines += [f"#define {signal_macro(prefix, p.name)} {p.offset}  /* the input {p.name} */"
                     for p in inputs if signal_macro(prefix, p.name) not in
                     {signal_macro(prefix, s) for s in signals}]
    limits = [comment(f"   {lim.signal}: |value| <= {lim.bound:g}") for lim in plan.limits]
    about = comment(getattr(getattr(diagram, "spec", None), "description", "") or "")
    integration = _integration_line(plan)
    return f"""/* {prefix}.h: the diagram '{diagram.name}' as a C program, generated by blocks (do not edit).{chr(10) + '   ' + about if about else ''}

   One tick k (t = k T, T = {c_double(plan.T)} s) as `blocks run` computes it with the compiled
   engine: the outputs of every block from the state and the inputs, a check that every signal and
   state is finite (and within its limit), then the updates, x[k] -> x[k+1].{integration}
   Standard C99, libc and libm only:

       cc -std=c99 -O2 -ffp-contract=off your_main.c {units} -lm

   (-ffp-contract=off as blocks builds its kernels: no fused multiply-adds, the engine's bits.)
   Every value lives in one {prefix}_model (no allocation, no globals but constant tables):
   m.signals holds every signal and state at the columns below; m.tick is k.

{usage(prefix)}

   Inputs (the diagram's Inport blocks; held until set again), by their column in signals:
{chr(10).join(port_lines(prefix, inputs, 'input')) or '   (none)'}
   Outputs (the diagram's {output_kind}), by their column in signals:
{chr(10).join(port_lines(prefix, outputs, 'output')) or '   (none)'}
   Limits (beyond them a tick diverges, as in blocks):
{chr(10).join(limits) or '   (none)'}
   Blocks and their parameters (fixed in this program; their units as 'blocks list TYPE' gives):
{chr(10).join(parameter_lines(diagram))}
*/
#ifndef {guard}
#define {guard}

#define {prefix.upper()}_T {c_double(plan.T)}  /* s: the sample time */
#define {prefix.upper()}_WIDTH {width}  /* doubles in signals */
#define {prefix.upper()}_STEPS {int(round(diagram.duration / plan.T)) if getattr(diagram, 'duration', None) else 0}  /* ticks of the diagram's run */

/* every signal and state: its first column in signals */
{chr(10).join(signal_lines)}

{chr(10).join(writer.typedefs)}

/* the kernels' jobs: what each C function of a block is called with (pointers into the model;
   {prefix}_bind sets them) */
typedef struct {{
{job_fields or '    char none;'}
}} {prefix}_jobs;

typedef struct {{
    long tick;                    /* k: the tick whose outputs come next, t = k T */
    double signals[{width}];          /* every signal and state */
{data_fields}
    long diverged;                /* the first column found non-finite or beyond its limit, or -1 */
    {prefix}_jobs jobs;
}} {prefix}_model;

/* the state at t = 0 and the outputs of tick 0; returns 0, or 1 if they diverge */
int {prefix}_init({prefix}_model *m);
/* point the jobs into *m again, after the model was copied (memcpy, a saved state) */
void {prefix}_bind({prefix}_model *m);
/* the outputs of tick m->tick from its state and inputs; returns 0, or 1 if a signal or state is
   non-finite or beyond its limit (m->diverged is its column, {prefix}_signal_at names it) */
int {prefix}_outputs({prefix}_model *m);
/* the updates of tick m->tick, which must follow its outputs; m->tick + 1 after */
void {prefix}_update({prefix}_model *m);
/* one tick: the updates of tick m->tick (whose outputs are in signals), then the outputs of the
   next with the inputs as they are; returns 0, or 1 if those diverge (as {prefix}_outputs) */
int {prefix}_step({prefix}_model *m);
{_exchange_declarations(prefix, states)}/* nothing to free: the model holds no resources; clears it */
void {prefix}_terminate({prefix}_model *m);
/* the name of the signal or state at a column of signals ("" beyond them) */
const char *{prefix}_signal_at(long column);

#endif /* {guard} */
"""
