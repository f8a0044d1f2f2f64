"""Nonlinear blocks: switch, dead zone, quantizer, rate limiter and a 1-D lookup table."""
from __future__ import annotations

import numpy as np

from ..core import Block, Param, ops, register
from ..core.params import PerRow, check_row_counts, row_array, row_items


def elementwise_params(block: Block, names: tuple[str, ...]) -> tuple[list[np.ndarray], int | None]:
    """Parameters of ``block`` applied element by element to its input (bounds, rates, an
    interval): each a number or n values, one for all rows or one per row. Returns them
    broadcast together ((w,) or (batch, w) arrays) and the input width they fix (None: all
    scalars, the width comes from the driver); a DiagramError names the parameter whose size
    disagrees."""
    check_row_counts(block, names)
    arrays = [row_array(block, name) for name in names]
    sized = [(name, a.shape[-1]) for name, a in zip(names, arrays) if a.shape[-1] != 1]
    for name, size in sized[1:]:
        if size != sized[0][1]:
            raise block.param_error(name, f"has {size} elements but '{sized[0][0]}' has "
                                          f"{sized[0][1]}")
    return list(np.broadcast_arrays(*arrays)), (sized[0][1] if sized else None)


@register
class Switch(Block):
    """y = u1 where the control input u2 passes the criterion, else u3, as Simulink's Switch:
    ``criterion`` ">=" (u2 ≥ threshold), ">" (u2 > threshold) or "!=0" (u2 ≠ 0; NaN passes).
    u2 is one value (it switches every element) or as wide as u1 (element by element). Units:
    u1's and u3's, which must agree; the threshold has u2's."""

    replayable = True  # kernels read and write arena views and scratch only
    summary = "choose between two inputs by a threshold on a control input"
    criterion = Param(">=", kind="choice", choices=(">=", ">", "!=0"),
                      doc="u1 passes where u2 >= threshold, u2 > threshold, or u2 != 0")
    threshold = Param(0.0, per_row=True, doc="threshold on u2 (units of u2)")
    width = Param(None, kind="int", optional=True, minimum=1,
                  doc="width of u1, u3 and y (default: taken from the drivers)")

    def setup(self):
        self.add_input("u1", self.width, doc="passed where the control passes")
        self.add_input("u2", None, doc="control: one value, or one per element of u1")
        self.add_input("u3", self.width, like="u1", doc="passed where the control fails")
        self.add_output("y", self.width, like="u1", doc="u1 or u3, element by element")
        self._threshold = (np.array(self.threshold, dtype=float)[:, None]
                           if isinstance(self.threshold, PerRow) else np.array([[self.threshold]]))

    def init(self, ctx):
        width, control = ctx.u1.shape[1], ctx.u2.shape[1]
        if control not in (1, width):
            raise ValueError(f"the control u2 has width {control}: give one value or {width} "
                             f"(u1's width)")
        ctx._mask = np.zeros(ctx.u2.shape, dtype=bool)
        ctx._compare = {">=": np.greater_equal, ">": np.greater, "!=0": np.not_equal}[self.criterion]
        ctx._against = 0.0 if self.criterion == "!=0" else self._threshold

    def outputs(self, t, ctx):
        ctx._compare(ctx.u2, ctx._against, out=ctx._mask)
        np.copyto(ctx.y, ctx.u3)
        np.copyto(ctx.y, ctx.u1, where=ctx._mask)

    def tick_ops(self, ctx):
        return [ops.Select(ctx.y, ctx.u1, ctx.u2, ctx.u3, self._threshold, self.criterion)], None


@register
class DeadZone(Block):
    """Zero output inside [lower, upper], the input less the nearer bound outside it, as
    Simulink's Dead Zone: y = u − upper for u > upper, u − lower for u < lower, else 0
    (element-wise; bounds in units of u, lower ≤ upper)."""

    replayable = True  # kernels read and write arena views only
    summary = "zero inside a band, offset outside it"
    lower = Param(-0.5, kind="array", ndim=(0, 1), per_row=True, doc="start of the dead zone")
    upper = Param(0.5, kind="array", ndim=(0, 1), per_row=True, doc="end of the dead zone")

    def setup(self):
        (self._lower, self._upper), width = elementwise_params(self, ("lower", "upper"))
        if np.any(self._lower > self._upper):
            raise self.param_error("upper", "must be >= lower")
        self.add_input("u", width, doc="input")
        self.add_output("y", like="u", doc="u less its clip to [lower, upper], units of u")

    def outputs(self, t, ctx):
        np.clip(ctx.u, self._lower, self._upper, out=ctx.y)
        np.subtract(ctx.u, ctx.y, out=ctx.y)

    def tick_ops(self, ctx):
        # nonzero bounds only, as Saturation's: np.clip's zero of the other sign is not fixed
        if np.any(self._lower == 0.0) or np.any(self._upper == 0.0):
            return None, None
        return [ops.Clip(ctx.y, ctx.u, self._lower, self._upper),
                ops.SignedSum(ctx.y, [ctx.u, ctx.y], "+-")], None


@register
class Quantizer(Block):
    """y = q·round(u / q), element-wise: u rounded to the nearest multiple of the interval q
    (units of u), halves to even (IEEE round-to-nearest, np.rint: 2.5·q gives 2·q), as
    Simulink's Quantizer up to the halves (MATLAB's round takes them away from zero)."""

    replayable = True  # kernels read and write arena views only
    summary = "round to multiples of an interval"
    interval = Param(0.5, kind="array", ndim=(0, 1), per_row=True,
                     doc="quantization interval q > 0 (units of u)")

    def setup(self):
        (self._interval,), width = elementwise_params(self, ("interval",))
        if np.any(self._interval <= 0):
            raise self.param_error("interval", "must be positive")
        self.add_input("u", width, doc="input")
        self.add_output("y", like="u", doc="nearest multiple of q, units of u")

    def outputs(self, t, ctx):
        np.divide(ctx.u, self._interval, out=ctx.y)
        np.rint(ctx.y, out=ctx.y)
        np.multiply(ctx.y, self._interval, out=ctx.y)

    def tick_ops(self, ctx):
        return [ops.Quantize(ctx.y, ctx.u, self._interval)], None


@register
class RateLimiter(Block):
    """Limits how fast the output moves, as Simulink's Rate Limiter: each tick
    y[k] = y[k−1] + clip(u[k] − y[k−1], falling·dt, rising·dt), element-wise (dt the block's
    sample time, s). With ``initial`` unset y[0] = u[0]; otherwise y[−1] = initial."""

    replayable = True  # kernels read and write arena views and states only
    summary = "limit the rising and falling rate of a signal"
    rising = Param(1.0, kind="array", ndim=(0, 1), per_row=True,
                   doc="largest rate of increase, > 0 (units of u per s)")
    falling = Param(-1.0, kind="array", ndim=(0, 1), per_row=True,
                    doc="largest rate of decrease, < 0 (units of u per s)")
    initial = Param(None, kind="array", ndim=(0, 1), optional=True, per_row=True,
                    doc="y[-1] (units of u); unset: y[0] = u[0]")

    def setup(self):
        (self._rising, self._falling), width = elementwise_params(self, ("rising", "falling"))
        if np.any(self._rising <= 0):
            raise self.param_error("rising", "must be positive (units of u per s)")
        if np.any(self._falling >= 0):
            raise self.param_error("falling", "must be negative (units of u per s), as Simulink's "
                                              "falling slew rate")
        self.add_input("u", width, doc="input")
        self.add_output("y", like="u", doc="rate-limited input, units of u")
        self.add_state("previous", like="u", doc="y[k-1]")
        self.add_state("primed", 1, doc="1 once y[k-1] is known")
        self._initial = row_array(self, "initial")

    def reset(self, ctx):
        ctx.previous[...] = 0.0 if self._initial is None else self._initial
        ctx.primed[...] = 0.0 if self._initial is None else 1.0

    def init(self, ctx):
        width = ctx.u.shape[1]
        ctx._lower = np.broadcast_to(self._falling * ctx.dt, (ctx.batch, width)).copy()
        ctx._upper = np.broadcast_to(self._rising * ctx.dt, (ctx.batch, width)).copy()
        ctx._unprimed = np.zeros((ctx.batch, 1), dtype=bool)

    def outputs(self, t, ctx):
        np.subtract(ctx.u, ctx.previous, out=ctx.y)
        np.clip(ctx.y, ctx._lower, ctx._upper, out=ctx.y)
        np.add(ctx.y, ctx.previous, out=ctx.y)
        np.equal(ctx.primed, 0.0, out=ctx._unprimed)
        np.copyto(ctx.y, ctx.u, where=ctx._unprimed)

    def update(self, t, ctx):
        np.copyto(ctx.previous, ctx.y)
        ctx.primed[...] = 1.0

    def tick_ops(self, ctx):
        op = ops.RateLimit(ctx.y, ctx.u, ctx.previous, ctx.primed, ctx._lower, ctx._upper)
        return [op], [op]


@register
class Lookup1D(Block):
    """y = f(u) element-wise, f the table through the points (breakpoints[i], values[i]), as
    Simulink's 1-D Lookup Table: ``interpolation`` linear, or flat (the value of the segment's
    left point); outside the breakpoints ``extrapolation`` clip (the end values) or linear (the
    end segments extended). Units: u's are the breakpoints', y's the values'."""

    replayable = True  # kernels read and write arena views and scratch only
    summary = "interpolated 1-D lookup table"
    breakpoints = Param(kind="array", ndim=1, doc="strictly increasing input values (units of u)")
    values = Param(kind="array", ndim=1, per_row=True,
                   doc="output at each breakpoint (units of y)")
    interpolation = Param("linear", kind="choice", choices=("linear", "flat"),
                          doc="between breakpoints: linear, or flat (the left point's value)")
    extrapolation = Param("clip", kind="choice", choices=("clip", "linear"),
                          doc="outside the breakpoints: the end values, or the end segments "
                              "extended")
    example_params = {"breakpoints": [-1.0, 0.0, 2.0], "values": [1.0, 0.0, 4.0]}

    def setup(self):
        x = np.asarray(self.breakpoints, dtype=float)
        if x.size < 2 or np.any(np.diff(x) <= 0):
            raise self.param_error("breakpoints", f"needs at least 2 strictly increasing values, "
                                                  f"got {x.tolist()}")
        tables = [np.asarray(v, dtype=float) for v in row_items(self.values)]
        for f in tables:
            if f.shape != x.shape:
                raise self.param_error("values", f"has {f.size} values for {x.size} breakpoints")
        if self.interpolation == "flat" and self.extrapolation == "linear":
            raise self.param_error("extrapolation", "a flat table holds its end values: give "
                                                    "extrapolation: clip")
        self._x = x
        self._f = np.stack(tables)  # (1, n), or (batch, n) per row
        self._s = (np.diff(self._f, axis=1) / np.diff(x) if self.interpolation == "linear"
                   else np.zeros((len(tables), x.size - 1)))
        self._per_row = isinstance(self.values, PerRow)
        self.add_input("u", None, doc="input (units of the breakpoints)")
        self.add_output("y", like="u", doc="table value at u (units of the values)")

    def init(self, ctx):
        shape = (ctx.batch, ctx.u.shape[1])
        ctx._segment = np.zeros(shape, dtype=np.intp)
        ctx._row = np.arange(ctx.batch)[:, None] if self._per_row else 0
        ctx._below = np.zeros(shape, dtype=bool)
        ctx._above = np.zeros(shape, dtype=bool)

    def outputs(self, t, ctx):
        x, f, s, i = self._x, self._f, self._s, ctx._segment
        i[...] = np.searchsorted(x, ctx.u, side="right")
        np.subtract(i, 1, out=i)
        np.clip(i, 0, x.size - 2, out=i)
        np.subtract(ctx.u, x[i], out=ctx.y)
        np.multiply(s[ctx._row, i], ctx.y, out=ctx.y)
        np.add(f[ctx._row, i], ctx.y, out=ctx.y)
        if self.extrapolation == "clip":
            np.less_equal(ctx.u, x[0], out=ctx._below)
            np.greater_equal(ctx.u, x[-1], out=ctx._above)
            np.copyto(ctx.y, f[:, :1], where=ctx._below)
            np.copyto(ctx.y, f[:, -1:], where=ctx._above)

    def tick_ops(self, ctx):
        return [ops.Interpolate(ctx.y, ctx.u, self._x, self._f, self._s,
                                self.extrapolation == "clip")], None
