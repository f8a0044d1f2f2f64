"""Sources: blocks with outputs and no inputs."""
from __future__ import annotations

import numpy as np

from ..core import Block, Param, register
from ..core.params import PerRow, check_row_widths, row_array


def _vector(value) -> np.ndarray:
    return np.atleast_1d(np.asarray(value, dtype=float))


@register
class Constant(Block):
    """y = value, for ever."""

    replayable = True  # kernels read and write arena views and scratch only
    summary = "constant vector"
    value = Param(kind="array", ndim=(0, 1), per_row=True, doc="output value (scalar or vector)")

    def setup(self):
        check_row_widths(self, ("value",))
        self._value = row_array(self, "value")  # (w,), or (batch, w) per row
        self.add_output("y", self._value.shape[-1], depends_on=(), doc="the constant")

    def reset(self, ctx):
        ctx.y[...] = self._value


@register
class Inport(Block):
    """An input set from outside the diagram (co-simulation, interactive use) with
    ``Simulator.set_input``; holds its value until set again."""

    summary = "external input, set with Simulator.set_input"
    external_input = True
    width = Param(1, kind="int", minimum=1, doc="signal width")
    value = Param(0.0, kind="array", ndim=(0, 1), doc="value until the first set_input")

    def setup(self):
        v = _vector(self.value)
        if v.size not in (1, self.width):
            raise self.param_error("value", f"has {v.size} elements, width is {self.width}")
        self.add_output("y", self.width, depends_on=(), doc="the value last set")

    def reset(self, ctx):
        ctx.y[...] = _vector(self.value)


@register
class Step(Block):
    """y = before for t < time, after from t >= time: the step lands on the block's first tick
    at or after ``time`` (with ``every: n``, the first multiple of n·T)."""

    summary = "step at a given time"
    time_varying = True  # hybrid diagrams: re-evaluated inside the integration
    time = Param(0.0, unit="s", per_row=True, doc="step time")
    before = Param(0.0, kind="array", ndim=(0, 1), per_row=True, doc="value before the step")
    after = Param(1.0, kind="array", ndim=(0, 1), per_row=True, doc="value from the step on")

    def setup(self):
        check_row_widths(self, ("before", "after"))
        b, a = row_array(self, "before"), row_array(self, "after")  # (w,) or (batch, w)
        if b.shape[-1] != a.shape[-1] and 1 not in (b.shape[-1], a.shape[-1]):
            raise self.param_error("after", f"has {a.shape[-1]} elements but 'before' has {b.shape[-1]}")
        # the counts (check_row_widths) and the widths agree, so the levels broadcast
        self._before, self._after = np.broadcast_arrays(b, a)
        self._time = row_array(self, "time")[:, 0] if isinstance(self.time, PerRow) else None  # (batch,)
        self.add_output("y", self._before.shape[-1], depends_on=(), doc="stepped value")

    def outputs(self, t, ctx):
        # the tiny tolerance absorbs round-off in k·T, so a step at time = k·T lands on tick k
        if self._time is None:
            ctx.y[...] = self._after if t >= self.time - 1e-9 * ctx.T else self._before
        else:
            stepped = t >= self._time - 1e-9 * ctx.T
            ctx.y[...] = np.where(stepped[:, None], self._after, self._before)


@register
class Sine(Block):
    """y = offset + amplitude·sin(2π·frequency·t + phase), element-wise."""

    summary = "sine wave"
    time_varying = True  # hybrid diagrams: re-evaluated inside the integration
    amplitude = Param(1.0, kind="array", ndim=(0, 1), per_row=True, doc="amplitude")
    frequency = Param(1.0, kind="array", ndim=(0, 1), unit="Hz", per_row=True, doc="frequency")
    phase = Param(0.0, kind="array", ndim=(0, 1), unit="rad", per_row=True, doc="phase at t = 0")
    offset = Param(0.0, kind="array", ndim=(0, 1), per_row=True, doc="constant added")

    def setup(self):
        names = ("amplitude", "frequency", "phase", "offset")
        check_row_widths(self, names)
        try:
            parts = np.broadcast_arrays(*(row_array(self, name) for name in names))
        except ValueError:
            raise self.param_error("amplitude", "amplitude, frequency, phase and offset must "
                                   "have one length (or be scalars), and as many per-row "
                                   "values") from None
        self._amp, freq, self._phase, self._offset = (np.array(p) for p in parts)
        self._omega = 2 * np.pi * freq
        # one value for all rows: compute row 0 and copy it; per row: compute every row
        self._per_row = self._amp.ndim == 2
        self.add_output("y", self._amp.shape[-1], depends_on=(), doc="sine value")

    def outputs(self, t, ctx):
        y = ctx.y if self._per_row else ctx.y[0]
        np.multiply(self._omega, t, out=y)
        y += self._phase
        np.sin(y, out=y)
        y *= self._amp
        y += self._offset
        if not self._per_row:
            ctx.y[1:] = y
