"""Sources: blocks with outputs and no inputs."""
from __future__ import annotations

import numpy as np

from ..core import Block, Param, register
from ..core.params import PerRow


def _vector(value) -> np.ndarray:
    return np.atleast_1d(np.asarray(value, dtype=float))


@register
class Constant(Block):
    """y = value, for ever."""

    replayable = True  # kernels read and write arena views and scratch only
    summary = "constant vector"
    value = Param(kind="array", ndim=(0, 1), per_row=True, doc="output value (scalar or vector)")

    def setup(self):
        values = [_vector(v) for v in (self.value if isinstance(self.value, PerRow) else [self.value])]
        if len({v.size for v in values}) > 1:
            raise self.param_error("value", "per-row values must all have one size")
        self._value = np.stack(values) if isinstance(self.value, PerRow) else values[0]
        self.add_output("y", values[0].size, depends_on=(), doc="the constant")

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
    time = Param(0.0, unit="s", doc="step time")
    before = Param(0.0, kind="array", ndim=(0, 1), doc="value before the step")
    after = Param(1.0, kind="array", ndim=(0, 1), doc="value from the step on")

    def setup(self):
        b, a = _vector(self.before), _vector(self.after)
        if b.size != a.size and 1 not in (b.size, a.size):
            raise self.param_error("after", f"has {a.size} elements but 'before' has {b.size}")
        self._before, self._after = np.broadcast_arrays(b, a)
        self.add_output("y", self._before.size, depends_on=(), doc="stepped value")

    def outputs(self, t, ctx):
        # the tiny tolerance absorbs round-off in k·T, so a step at time = k·T lands on tick k
        ctx.y[...] = self._after if t >= self.time - 1e-9 * ctx.T else self._before


@register
class Sine(Block):
    """y = offset + amplitude·sin(2π·frequency·t + phase), element-wise."""

    summary = "sine wave"
    amplitude = Param(1.0, kind="array", ndim=(0, 1), doc="amplitude")
    frequency = Param(1.0, kind="array", ndim=(0, 1), unit="Hz", doc="frequency")
    phase = Param(0.0, kind="array", ndim=(0, 1), unit="rad", doc="phase at t = 0")
    offset = Param(0.0, kind="array", ndim=(0, 1), doc="constant added")

    def setup(self):
        try:
            parts = np.broadcast_arrays(*(_vector(v) for v in (self.amplitude, self.frequency,
                                                                self.phase, self.offset)))
        except ValueError:
            raise self.param_error("amplitude", "amplitude, frequency, phase and offset must "
                                   "have one length (or be scalars)") from None
        self._amp, freq, self._phase, self._offset = (np.array(p) for p in parts)
        self._omega = 2 * np.pi * freq
        self.add_output("y", self._amp.size, depends_on=(), doc="sine value")

    def outputs(self, t, ctx):
        np.multiply(self._omega, t, out=ctx.y[0])
        ctx.y[0] += self._phase
        np.sin(ctx.y[0], out=ctx.y[0])
        ctx.y[0] *= self._amp
        ctx.y[0] += self._offset
        ctx.y[1:] = ctx.y[0]
