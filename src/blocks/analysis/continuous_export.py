"""A purely continuous diagram as a continuous-time python-control system (``nlsys``, dt = 0).

Its states are the diagram's continuous states (labels ``block.state[i]``, in the order of
:func:`blocks.analysis.export.initial_state`), its inputs the ``Inport`` blocks and its outputs
the recorded signals (labels ``block:port[i]``), as :func:`~blocks.analysis.export.to_control`
labels them. The update and output functions evaluate the diagram itself at (t, x, u): a
Simulator of it, whose continuous states and inputs they set, computes the outputs and the
derivatives with the blocks' own code (:class:`blocks.core.continuous.ContinuousPart`), so
``control.input_output_response`` of it equals a run to the solvers' tolerances.
"""
from __future__ import annotations

import numpy as np

from ..core.diagram import Diagram
from ..core.errors import DiagramError
from ..core.simulator import Simulator
from .export import ANALYSIS_ENGINE, Layout, diagram_seed

__all__ = ["to_continuous_control"]


def _check_purely_continuous(diagram: Diagram) -> None:
    if not any(blk.continuous_states for blk in diagram.blocks.values()):
        raise DiagramError("to_control(continuous=True) needs continuous states; this diagram "
                           "has none (use to_control(diagram) for its discrete system)")
    for bname, blk in diagram.blocks.items():
        if blk.discrete_states or blk.every != 1:
            what = "discrete states " + ", ".join(blk.discrete_states) if blk.discrete_states \
                else f"'every: {blk.every}'"
            raise DiagramError(f"{blk.type_label()} has {what}, so the diagram is not purely "
                               f"continuous; to_control(diagram) gives its sampled system",
                               block=bname, location=blk.location)


def to_continuous_control(diagram: Diagram, seed: int | None = None):
    """The purely continuous ``diagram`` as a ``control.NonlinearIOSystem`` with dt = 0 (see
    the module docstring); ``seed`` as for :func:`~blocks.analysis.export.to_control`. A
    block with discrete states or ``every`` > 1 is a DiagramError naming it."""
    import control

    _check_purely_continuous(diagram)
    layout = Layout.of(diagram)
    sim = Simulator(diagram, batch=1, seed=diagram_seed(diagram, seed), engine=ANALYSIS_ENGINE)
    part = sim._continuous
    slices = layout.state_slices()
    output_calls = [call for call in sim._phases[0][0]]

    def states_of(x) -> np.ndarray:
        X = np.empty((1, part.width))
        x = np.asarray(x, dtype=float).reshape(-1)
        for bname, sname, a, b in part.states:
            X[0, a:b] = x[slices[f"{bname}.{sname}"]]
        return X

    def set_inputs(u) -> None:
        u = np.asarray(u, dtype=float).reshape(-1)
        pos = 0
        for s in layout.inputs:
            w = layout.widths[s]
            sim.set_input(s, u[pos:pos + w])
            pos += w

    def evaluate(t, x, u) -> np.ndarray:
        """Every output at (t, x, u), in schedule order, so that the blocks between an Inport
        and a continuous block (not live: they only change at a tick) see this u; the states
        X, packed, are returned."""
        set_inputs(u)
        X = states_of(x)
        part.derivative(float(t), X)  # states into the arena, at time t
        with np.errstate(all="ignore"):
            for call in output_calls:
                call()
        return X

    def update(t, x, u, params):
        dx = part.derivative(float(t), evaluate(t, x, u))
        out = np.empty(layout.n_states)
        for bname, sname, a, b in part.states:
            out[slices[f"{bname}.{sname}"]] = dx[0, a:b]
        return out

    def output(t, x, u, params):
        evaluate(t, x, u)
        parts = [sim.view(s)[0] for s in layout.outputs]
        return np.concatenate(parts) if parts else np.zeros(0)

    return control.nlsys(update, output, states=layout.state_labels(),
                         inputs=layout.input_labels(), outputs=layout.output_labels(),
                         dt=0, name=diagram.name)
