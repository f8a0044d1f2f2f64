"""Signal sources: clock, ramp, pulse and square waves, a time series from a table or a CSV
file, and Gaussian white noise."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..core import Block, Param, ops, register
from ..core.params import PerRow, check_row_widths, row_array, row_items

#: a tick at t = k·T belongs to an edge or sample time within this fraction of T below it (the
#: round-off of k·T), as Step's
_TICK_TOLERANCE = 1e-9


@register
class Clock(Block):
    """y = t, the simulation time in s at each of the block's ticks."""

    replayable = True  # nothing lasts between ticks
    summary = "simulation time"

    def setup(self):
        self.add_output("y", 1, depends_on=(), unit="s", doc="time")

    def outputs(self, t, ctx):
        ctx.y[...] = t

    def tick_ops(self, ctx):
        # 0 + 1·max(t − 0, 0) is t to the bit for t = k·T ≥ 0
        return [ops.Ramp(ctx.y, ctx.T, np.zeros(1), np.ones(1), np.zeros(1))], None


@register
class Ramp(Block):
    """y = offset before ``start``, offset + slope·(t − start) from it (s), element-wise, as
    Simulink's Ramp (its "initial output" is ``offset``)."""

    replayable = True  # nothing lasts between ticks
    summary = "ramp from a start time"
    slope = Param(1.0, kind="array", ndim=(0, 1), per_row=True, doc="rate (units of y per s)")
    start = Param(0.0, kind="array", ndim=(0, 1), unit="s", per_row=True,
                  doc="time the ramp starts")
    offset = Param(0.0, kind="array", ndim=(0, 1), per_row=True, doc="output before the start")

    def setup(self):
        names = ("slope", "start", "offset")
        check_row_widths(self, names)
        try:
            self._slope, self._start, self._offset = (np.array(a) for a in np.broadcast_arrays(
                *(row_array(self, name) for name in names)))
        except ValueError:
            raise self.param_error("slope", "slope, start and offset must have one length (or "
                                            "be scalars)") from None
        self.add_output("y", self._slope.shape[-1], depends_on=(), doc="ramp value")

    def outputs(self, t, ctx):
        np.subtract(t, self._start, out=ctx.y)
        np.maximum(ctx.y, 0.0, out=ctx.y)  # t − start is never −0.0 (t ≥ +0), so no zero's sign
        np.multiply(ctx.y, self._slope, out=ctx.y)
        np.add(ctx.y, self._offset, out=ctx.y)

    def tick_ops(self, ctx):
        return [ops.Ramp(ctx.y, ctx.T, self._start, self._slope, self._offset)], None


class _PulseSource(Block):
    """A periodic two-level wave counted in the block's samples: high for the first
    ``high_ticks`` samples of each period from the delay on, low before the delay and for the
    rest of each period. Subclasses set ``_high``, ``_low`` ((w,) or (batch, w)) and
    ``_duty`` in setup before calling :meth:`_declare`."""

    replayable = True  # nothing lasts between ticks
    period = Param(1.0, unit="s", minimum=0.0, doc="period, a whole number of the block's samples")
    delay = Param(0.0, unit="s", minimum=0.0,
                  doc="phase delay: the first period starts here, a whole number of samples")

    def _samples(self, param: str) -> int:
        """Parameter ``param`` (s) in the block's samples (at dt = 1 s outside a diagram)."""
        dt = self.sample_time or 1.0
        value = getattr(self, param)
        n = round(value / dt)
        if abs(value / dt - n) > 1e-6:
            raise self.param_error(param, f"must be a whole number of the block's samples (dt = "
                                          f"{dt:g} s), got {value:g} s = {value / dt:g} samples")
        return n

    def _declare(self, doc: str) -> None:
        self._period_ticks = self._samples("period")
        if self._period_ticks < 1:
            raise self.param_error("period", "must be at least one sample")
        self._delay_ticks = self._samples("delay")
        self._high_ticks = int(np.floor(self._duty * self._period_ticks + 0.5))
        self._high, self._low = (np.array(a) for a in np.broadcast_arrays(self._high, self._low))
        self.add_output("y", self._high.shape[-1], depends_on=(), doc=doc)

    def _is_high(self, j: int) -> bool:
        return j >= self._delay_ticks and (j - self._delay_ticks) % self._period_ticks < self._high_ticks

    def outputs(self, t, ctx):
        ctx.y[...] = self._high if self._is_high(int(round(t / ctx.dt))) else self._low

    def tick_ops(self, ctx):
        return [ops.PulseTrain(ctx.y, self.every, self._period_ticks, self._delay_ticks,
                               self._high_ticks, self._high, self._low)], None


@register
class Pulse(_PulseSource):
    """A pulse train, as Simulink's Pulse Generator: ``high`` for the first duty·period of each
    period (rounded to whole samples, halves up) from ``delay`` on, ``low`` before the delay
    and for the rest of each period. Period and delay (s) are whole numbers of the block's
    samples; the levels are element-wise (units of y)."""

    summary = "periodic pulse train"
    high = Param(1.0, kind="array", ndim=(0, 1), per_row=True, doc="level during a pulse")
    low = Param(0.0, kind="array", ndim=(0, 1), per_row=True, doc="level between pulses")
    duty = Param(0.5, minimum=0.0, maximum=1.0, doc="fraction of the period at the high level")

    def setup(self):
        check_row_widths(self, ("high", "low"))
        self._high, self._low = row_array(self, "high"), row_array(self, "low")
        if self._high.shape[-1] not in (1, self._low.shape[-1]) and self._low.shape[-1] != 1:
            raise self.param_error("low", f"has {self._low.shape[-1]} elements but 'high' has "
                                          f"{self._high.shape[-1]}")
        self._duty = self.duty
        self._declare("high or low level")


@register
class SquareWave(_PulseSource):
    """y = offset + amplitude for the first half of each period (rounded to whole samples,
    halves up) from ``delay`` on, offset − amplitude before the delay and for the second half.
    Period and delay (s) are whole numbers of the block's samples; amplitude and offset are
    element-wise (units of y)."""

    summary = "square wave"
    amplitude = Param(1.0, kind="array", ndim=(0, 1), per_row=True, doc="half the peak-to-peak swing")
    offset = Param(0.0, kind="array", ndim=(0, 1), per_row=True, doc="mean level")

    def setup(self):
        check_row_widths(self, ("amplitude", "offset"))
        try:
            amplitude, offset = np.broadcast_arrays(row_array(self, "amplitude"),
                                                    row_array(self, "offset"))
        except ValueError:
            raise self.param_error("offset", "amplitude and offset must have one length (or be "
                                             "scalars)") from None
        self._high, self._low, self._duty = offset + amplitude, offset - amplitude, 0.5
        self._declare("offset ± amplitude")


def diagram_relative_path(block: Block, param: str) -> Path:
    """The file named by ``param`` of ``block``, absolute: a relative path given in a diagram
    file is relative to that file's folder; one from Python or ``--set``, to the working folder
    (the rule of the FMU block's ``path``)."""
    where = block.param_locations.get(param, block.location)
    source = None if where is None or (where.file or "").startswith("--set") else where.file
    path = Path(getattr(block, param)).expanduser()
    if not path.is_absolute() and source is not None and Path(source).is_file():
        path = Path(source).resolve().parent / path
    return Path(os.path.abspath(path))


def read_series_csv(block: Block, path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(time (n,), values (n, w)) from a CSV file: a column of times (s) then one per output
    element, comma-separated, with an optional header line; a DiagramError names the block,
    its ``file`` parameter and the file's line for anything else."""
    try:
        lines = path.read_text().splitlines()
    except OSError as exc:
        raise block.param_error("file", f"cannot read {path}: {exc.strerror or exc}") from None
    rows, width = [], None
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        fields = line.split(",")
        try:
            row = [float(f) for f in fields]
        except ValueError:
            if not rows and width is None:  # a header line names the columns
                width = len(fields)
                continue
            raise block.param_error("file", f"{path}:{number}: not a row of numbers: "
                                            f"{line.strip()[:60]!r}") from None
        if width is not None and len(row) != width:
            raise block.param_error("file", f"{path}:{number}: {len(row)} columns, the file's "
                                            f"first line has {width}")
        width = len(row)
        rows.append(row)
    if not rows or width < 2:
        raise block.param_error("file", f"{path}: needs rows of a time and at least one value")
    data = np.array(rows)
    if not np.all(np.isfinite(data)):
        raise block.param_error("file", f"{path}: has a value that is not a finite number")
    return data[:, 0], data[:, 1:]


#: a Table precomputes its samples at the block's ticks up to its last time while they take at
#: most this many values (64 MB); a longer one computes each tick's sample when it is reached
_MAX_TABULATED = 1 << 23


@register
class Table(Block):
    """A time series played back, as Simulink's From Workspace: at each tick, the sample at t
    from the points (time[i], values[i]) held (``interpolation: zoh``, the latest sample at or
    before t) or interpolated linearly between samples; before the first time the first value,
    after the last the last value is held. The series comes from ``time`` and ``values`` or
    from a CSV ``file`` (a column of times, then one per output element; an optional header
    line), whose relative path is relative to the diagram file that names it. Times in s;
    values in the output's units."""

    summary = "time series from arrays or a CSV file (zero-order hold or linear)"
    replayable = True  # kernels read tables and write arena views only
    time = Param(None, kind="array", ndim=1, optional=True, unit="s",
                 doc="sample times, increasing (with values)")
    values = Param(None, kind="array", ndim=(1, 2), optional=True, per_row=True,
                   doc="one sample per time: n numbers, or n rows of the output's width")
    file = Param(None, kind="str", optional=True,
                 doc="CSV file of time, value, ... rows instead of time and values; relative: "
                     "to the diagram file's folder")
    interpolation = Param("zoh", kind="choice", choices=("zoh", "linear"),
                          doc="zoh: hold each sample until the next; linear: interpolate")
    example_params = {"time": [0.0, 1.0, 2.0], "values": [0.0, 1.0, 0.5]}

    def setup(self):
        if self.file is not None:
            if self.time is not None or self.values is not None:
                raise self.param_error("file", "give either file or time and values, not both")
            self._path = diagram_relative_path(self, "file")
            time, values = read_series_csv(self, self._path)
            series = [values]
        else:
            self._path = None
            for name in ("time", "values"):
                if getattr(self, name) is None:
                    raise self.param_error(name, "is needed (time and values, or a file)")
            time = np.asarray(self.time, dtype=float)
            series = [np.asarray(v, dtype=float).reshape(len(v), -1) for v in row_items(self.values)]
            if len({s.shape for s in series}) > 1:
                raise self.param_error("values", "per-row series must all have one shape, got "
                                                 f"{sorted({s.shape for s in series})}")
        what = "file" if self.file is not None else "time"
        if time.size == 0 or np.any(np.diff(time) <= 0):
            raise self.param_error(what, "the sample times must be strictly increasing")
        if series[0].shape[0] != time.size:
            raise self.param_error("values", f"has {series[0].shape[0]} samples for {time.size} "
                                             f"times")
        self._time = time
        # rows grouped by their series: one table (and one native table op) per distinct one
        self._series = ([(None, series[0])] if not isinstance(self.values, PerRow) else
                        [(rows, np.asarray(v["values"], dtype=float).reshape(time.size, -1))
                         for rows, v in self.row_groups(["values"])])
        self.add_output("y", series[0].shape[1], depends_on=(), doc="the series at t")

    def depends_on_files(self):
        return {} if self._path is None else {"file": self._path}

    def _sample(self, series: np.ndarray, t: np.ndarray, dt: float) -> np.ndarray:
        """The series at the times ``t`` (s) of ticks dt (s) apart: (len(t), w)."""
        if self.interpolation == "linear":
            return np.stack([np.interp(t, self._time, column) for column in series.T], axis=1)
        # the latest sample at or before t, a tick's round-off below a sample time included
        slack = _TICK_TOLERANCE * dt
        i = np.searchsorted(self._time, t + slack, side="right") - 1
        return series[np.maximum(i, 0)]

    def init(self, ctx):
        ticks = max(1, int(np.ceil(self._time[-1] / ctx.dt - _TICK_TOLERANCE)) + 1)  # to the end
        ctx._groups = []
        for rows, series in self._series:
            fits = ticks * series.shape[1] <= _MAX_TABULATED
            table = self._sample(series, np.arange(ticks) * ctx.dt, ctx.dt) if fits else None
            ctx._groups.append((rows, series, table))

    def outputs(self, t, ctx):
        j = int(round(t / ctx.dt))
        for rows, series, table in ctx._groups:
            where = slice(None) if rows is None else rows
            if table is None:
                ctx.y[where] = self._sample(series, np.array([t]), ctx.dt)[0]
            else:
                ctx.y[where] = table[min(j, len(table) - 1)]

    def tick_ops(self, ctx):
        if any(table is None for _, _, table in ctx._groups):
            return None, None
        return [ops.HeldTable(table, self.every, [ctx.y], rows)
                for rows, _, table in ctx._groups], None


@register
class Noise(Block):
    """Gaussian white noise: y = mean + σ·n[k], n[k] independent standard normal draws, one per
    element, tick and batch row. σ is given per sample (``sigma``, units of y) or from a
    two-sided power spectral density (``psd``, units of y² per Hz), as Simulink's Band-Limited
    White Noise: σ = √(psd / dt), dt the block's sample time (s), so the noise has that PSD up
    to the Nyquist frequency 1/(2·dt). Each row draws from its own generator, seeded by the
    row's seed and the block's name (README, "Random numbers"), so a row of a batch gives what
    a lone run with that row's seed gives. No feedthrough; no compiled form (the draws are
    numpy's)."""

    summary = "Gaussian white noise (σ per sample or a PSD), seeded per row"
    sigma = Param(None, kind="array", ndim=(0, 1), optional=True, per_row=True,
                  doc="standard deviation per sample (units of y); default 1 unless psd is given")
    psd = Param(None, kind="array", ndim=(0, 1), optional=True, per_row=True,
                doc="power spectral density instead of sigma (units of y² per Hz)")
    mean = Param(0.0, kind="array", ndim=(0, 1), per_row=True, doc="mean (units of y)")
    width = Param(None, kind="int", optional=True, minimum=1,
                  doc="output width (default: the size of sigma, psd or mean)")

    def setup(self):
        if self.sigma is not None and self.psd is not None:
            raise self.param_error("psd", "give sigma or psd, not both")
        spread = "psd" if self.psd is not None else "sigma"
        names = (spread, "mean") if getattr(self, spread) is not None else ("mean",)
        check_row_widths(self, names)
        scale = row_array(self, spread) if getattr(self, spread) is not None else np.ones(1)
        if np.any(scale < 0):
            raise self.param_error(spread, "must be >= 0")
        mean = row_array(self, "mean")
        try:
            self._scale, self._mean = (np.array(a) for a in np.broadcast_arrays(scale, mean))
        except ValueError:
            raise self.param_error("mean", f"has {mean.shape[-1]} elements but '{spread}' has "
                                           f"{scale.shape[-1]}") from None
        width = self._scale.shape[-1]
        if self.width is not None and width not in (1, self.width):
            raise self.param_error("width", f"is {self.width} but {spread} and mean give {width} "
                                            f"elements")
        width = self.width or width
        self._scale, self._mean = (np.broadcast_to(a, a.shape[:-1] + (width,))
                                   for a in (self._scale, self._mean))
        self.add_output("y", width, depends_on=(), doc="mean + sigma · standard normal draw")
        self.add_state("draw", width, doc="this tick's standard normal draws")

    def init(self, ctx):
        ctx._sigma = np.sqrt(self._scale / ctx.dt) if self.psd is not None else self._scale

    def _draw(self, ctx) -> None:
        width = ctx.draw.shape[1]
        for row in range(ctx.batch):
            ctx.draw[row] = ctx.rngs[row].standard_normal(width)

    def reset(self, ctx):
        self._draw(ctx)

    def outputs(self, t, ctx):
        np.multiply(ctx.draw, ctx._sigma, out=ctx.y)
        np.add(ctx.y, self._mean, out=ctx.y)

    def update(self, t, ctx):
        self._draw(ctx)
