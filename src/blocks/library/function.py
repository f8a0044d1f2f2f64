"""A block computed by a Python callable (Python API and plugins only)."""
from __future__ import annotations

import numpy as np

from ..core import Block, Param, register
from ..core.params import row_array


@register
class Function(Block):
    """y = fn(t, u1, u2, …): a Python callable on the inputs, with declared widths, as
    Simulink's MATLAB Function. ``fn`` gets t (s) and each input as a read-only (batch, width)
    array and returns one output's values, or a tuple of one per output, each broadcastable to
    (batch, width) (a number, a width-vector for every row, or one row per batch row); a
    result of another shape is an error naming the block and output. With ``feedthrough:
    false`` the outputs are fn of the previous tick's inputs (y[k] = fn(t[k−1], u[k−1]),
    y[0] = ``initial``), so the block breaks algebraic loops. Units are fn's.

    A diagram file cannot give ``fn`` (YAML names no code): build the block from Python, or
    register a block type of your own in a plugin module."""

    summary = "a Python callable on the inputs (Python API and plugins only)"
    fn = Param(kind="object", doc="callable fn(t, u1, u2, ...) -> y or (y1, y2, ...); Python "
                                  "only: a diagram file names no code, so build this block from "
                                  "Python, or register a block type of your own in a plugin")
    input_widths = Param((1,), kind="int_list", doc="width of each input u1, u2, ...")
    output_widths = Param((1,), kind="int_list", doc="width of each output y1, y2, ... "
                                                     "(one output: y)")
    feedthrough = Param(True, kind="bool",
                        doc="fn reads this tick's inputs (false: the previous tick's, delayed)")
    initial = Param(0.0, kind="array", ndim=(0, 1), per_row=True,
                    doc="output at the first tick without feedthrough")
    example_params = {"fn": np.negative}

    def setup(self):
        if not callable(self.fn):
            raise self.param_error("fn", f"must be callable, got {type(self.fn).__name__}")
        if 0 in self.input_widths or not self.output_widths or 0 in self.output_widths:
            raise self.param_error("input_widths" if 0 in self.input_widths else "output_widths",
                                   "widths must be positive, and one output at least")
        for i, w in enumerate(self.input_widths):
            self.add_input(f"u{i + 1}", w, doc=f"argument {i + 1} of fn")
        self._names = (["y"] if len(self.output_widths) == 1 else
                       [f"y{i + 1}" for i in range(len(self.output_widths))])
        deps = "*" if self.feedthrough else ()
        for name, w in zip(self._names, self.output_widths):
            self.add_output(name, w, depends_on=deps, doc="fn's result")
            if not self.feedthrough:
                self.add_state(f"held_{name}", w, initial=row_array(self, "initial"),
                               doc=f"fn's {name} at the previous tick")

    def _call(self, t, ctx, into: list[np.ndarray]) -> None:
        result = self.fn(t, *(getattr(ctx, f"u{i + 1}") for i in range(len(self.input_widths))))
        if len(into) > 1:
            if not isinstance(result, (tuple, list)) or len(result) != len(into):
                raise ValueError(f"fn must return a tuple of {len(into)} outputs "
                                 f"({', '.join(self._names)}), got {type(result).__name__}")
        else:
            result = (result,)
        for name, out, value in zip(self._names, into, result):
            try:
                out[...] = np.broadcast_to(np.asarray(value, dtype=float), out.shape)
            except (ValueError, TypeError):
                raise ValueError(f"fn's {name} has shape {np.shape(value)}, expected "
                                 f"{out.shape} (batch, width) or ({out.shape[1]},)") from None

    def outputs(self, t, ctx):
        if self.feedthrough:
            self._call(t, ctx, [getattr(ctx, n) for n in self._names])
        else:
            for n in self._names:
                np.copyto(getattr(ctx, n), getattr(ctx, f"held_{n}"))

    def update(self, t, ctx):
        if not self.feedthrough:
            self._call(t, ctx, [getattr(ctx, f"held_{n}") for n in self._names])
