"""The C kernels of :mod:`blocks.core.ops` for the compiled engine's tick runner.

Blocks describe their ticks as operations (:meth:`Block.tick_ops
<blocks.core.block.Block.tick_ops>`: Sum, UnitDelay, Differencer, Mux, Demux, Saturation,
Integrator, a scalar Gain, the periodic trajectory table, the sweep's windowed square sum,
Product, MinMax, Abs, Switch, RateLimiter, Quantizer, DeadZone, TransportDelay, Lookup1D, Table, Clock,
Ramp and a whole-sample Pulse);
:func:`native_kernels_of` turns each into its C kernel, which does the same IEEE operations in
the same order as the block's numpy code, so the runner's results are bit-identical to the
Python loop's. Every view is a pointer to row 0 and a row step in doubles;
a view the C cannot take raises :class:`~blocks.codegen.runner.UnfitView`
(the run keeps the Python loop).
"""
from __future__ import annotations

import ctypes
from typing import Sequence

import numpy as np

from ..core import ops
from .csource import c_file
from .runner import _LONG, JOB, JOB_LONG, JOB_TICK, NativeKernel, UnfitView, c_library

__all__ = ["kernel_library", "sum_kernel", "row_copy_kernel", "table_kernel",
           "difference_kernels", "square_sum_kernel", "saturation_kernel", "scale_kernel",
           "integrator_kernels", "product_kernel", "extremum_kernel", "abs_kernel", "select_kernel",
           "rate_limit_kernels", "quantize_kernel", "held_table_kernel", "ramp_kernel", "pulse_kernel",
           "interpolate_kernel", "native_kernels_of"]

#: the kernels' C (``blocks_native_kernels.c``, next to this module)
_KERNELS_C = c_file("blocks_native_kernels.c")

_c_long, _c_double, _c_void_p = ctypes.c_long, ctypes.c_double, ctypes.c_void_p


class _View(ctypes.Structure):
    _fields_ = [("p", _c_void_p), ("step", _c_long)]


class _SumJob(ctypes.Structure):
    _fields_ = [("rows", _c_long), ("width", _c_long), ("n", _c_long), ("y", _View),
                ("u", _c_void_p), ("signs", _c_void_p)]


class _CopyJob(ctypes.Structure):
    _fields_ = [("rows", _c_long), ("width", _c_long), ("dst", _View), ("src", _View)]


class _TableJob(ctypes.Structure):
    _fields_ = [("table", _c_void_p), ("cycle", _c_long), ("columns", _c_long), ("every", _c_long),
                ("rows", _c_long), ("row_index", _c_void_p), ("n_out", _c_long), ("out", _c_void_p),
                ("widths", _c_void_p)]


class _DifferenceJob(ctypes.Structure):
    _fields_ = [("rows", _c_long), ("width", _c_long), ("inv_dt", _c_double), ("y", _View),
                ("u", _View), ("previous", _View), ("primed", _View)]


class _SquareSumJob(ctypes.Structure):
    _fields_ = [("rows", _c_long), ("width", _c_long), ("T", _c_double), ("half", _c_double),
                ("start", _c_double), ("stop", _c_double), ("has_stop", _c_long), ("u", _View),
                ("total", _View), ("last", _View)]


class _ClipJob(ctypes.Structure):
    _fields_ = [("rows", _c_long), ("width", _c_long), ("y", _View), ("u", _View),
                ("lower", _c_void_p), ("upper", _c_void_p)]


class _ScaleJob(ctypes.Structure):
    _fields_ = [("rows", _c_long), ("width", _c_long), ("y", _View), ("u", _View),
                ("k", _c_void_p), ("k_step", _c_long), ("k_col_step", _c_long)]


class _IntegratorJob(ctypes.Structure):
    _fields_ = [("rows", _c_long), ("width", _c_long), ("dt", _c_double), ("gain", _c_double),
                ("y", _View), ("u", _View), ("x", _View), ("primed", _View)]


class _SelectJob(ctypes.Structure):
    _fields_ = [("rows", _c_long), ("width", _c_long), ("control_width", _c_long),
                ("criterion", _c_long), ("y", _View), ("on", _View), ("control", _View),
                ("off", _View), ("threshold", _c_void_p), ("threshold_step", _c_long)]


class _RateLimitJob(ctypes.Structure):
    _fields_ = [("rows", _c_long), ("width", _c_long), ("y", _View), ("u", _View),
                ("previous", _View), ("primed", _View), ("lower", _c_void_p), ("upper", _c_void_p)]


class _QuantizeJob(ctypes.Structure):
    _fields_ = [("rows", _c_long), ("width", _c_long), ("y", _View), ("u", _View),
                ("interval", _c_void_p)]


class _RampJob(ctypes.Structure):
    _fields_ = [("rows", _c_long), ("width", _c_long), ("T", _c_double), ("y", _View),
                ("start", _c_void_p), ("slope", _c_void_p), ("offset", _c_void_p)]


class _PulseJob(ctypes.Structure):
    _fields_ = [("rows", _c_long), ("width", _c_long), ("every", _c_long), ("period", _c_long),
                ("delay", _c_long), ("high_ticks", _c_long), ("y", _View), ("high", _c_void_p),
                ("low", _c_void_p)]


class _InterpolateJob(ctypes.Structure):
    _fields_ = [("rows", _c_long), ("width", _c_long), ("n", _c_long), ("clip", _c_long),
                ("y", _View), ("u", _View), ("x", _c_void_p), ("values", _c_void_p),
                ("slopes", _c_void_p), ("per_row", _c_long)]


#: the structs the kernels take, as the C names them, checked against the C at load
_STRUCTS = (("View", _View), ("SumJob", _SumJob), ("CopyJob", _CopyJob), ("TableJob", _TableJob),
            ("DifferenceJob", _DifferenceJob), ("SquareSumJob", _SquareSumJob),
            ("ClipJob", _ClipJob), ("ScaleJob", _ScaleJob), ("IntegratorJob", _IntegratorJob),
            ("SelectJob", _SelectJob), ("RateLimitJob", _RateLimitJob),
            ("QuantizeJob", _QuantizeJob), ("RampJob", _RampJob), ("PulseJob", _PulseJob),
            ("InterpolateJob", _InterpolateJob))

_FUNCTIONS = ("native_sum", "native_copy", "native_table", "native_difference",
              "native_difference_update", "native_square_sum", "native_clip", "native_scale",
              "native_integrate_forward", "native_integrate_outputs", "native_integrate_update",
              "native_product", "native_abs", "native_select", "native_rate_limit",
              "native_rate_limit_update", "native_quantize", "native_held_table", "native_ramp",
              "native_pulse", "native_interpolate", "native_extremum")


def _declare(lib: ctypes.CDLL) -> None:
    """Every kernel is there (a library without one is not used); the runner calls them by
    address, so they need no argument types."""
    for name in _FUNCTIONS:
        getattr(lib, name)


def kernel_library() -> ctypes.CDLL:
    """The kernels' compiled library; raises :class:`~blocks.codegen.build.BuildError` when
    it cannot be had."""
    return c_library("blocks_native_kernels", _KERNELS_C, _STRUCTS, _declare)


def _address(lib, name: str) -> int:
    return ctypes.cast(getattr(lib, name), _c_void_p).value


def _view(a: np.ndarray, width: int) -> _View:
    """A (batch, width) float64 view with unit column step as (pointer to row 0, row step)."""
    if a.dtype != np.float64 or a.ndim != 2 or a.shape[1] != width or (
            width > 1 and a.strides[1] != 8) or a.strides[0] % 8:
        raise UnfitView(f"expected a (batch, {width}) float64 row view, got {a.shape} {a.dtype} "
                         f"strides {a.strides}")
    return _View(a.ctypes.data, a.strides[0] // 8)


def _constant(values, dtype=np.float64) -> np.ndarray:
    """A C-contiguous read-only copy of ``values``, which a kernel only reads: the C exporter
    makes such arrays constant data (:class:`~blocks.codegen.runner.NativeKernel`)."""
    out = np.array(values, dtype=dtype, order="C")
    out.flags.writeable = False
    return out


def _kernel(name: str, job, kind: int = JOB, keep=(), extra: int = 0) -> NativeKernel:
    return NativeKernel(_address(kernel_library(), name), ctypes.addressof(job), kind, extra,
                        keep=(job, keep), function=name)


def _chain_kernel(name: str, y: np.ndarray, inputs: Sequence[np.ndarray],
                  positive: Sequence[bool]) -> NativeKernel:
    """A kernel of a SumJob: inputs combined left to right, each one's operation chosen by
    ``positive`` (+1 or −1 in the job)."""
    rows, width = y.shape
    views = (_View * len(inputs))(*(_view(u, width) for u in inputs))
    sign_values = _constant([1 if p else -1 for p in positive], _LONG)
    job = _SumJob(rows=rows, width=width, n=len(inputs), y=_view(y, width),
                  u=ctypes.addressof(views), signs=sign_values.ctypes.data)
    return _kernel(name, job, keep=(views, sign_values, y, inputs))


def sum_kernel(y: np.ndarray, inputs: Sequence[np.ndarray], signs: str) -> NativeKernel:
    """y = ±u1 ± u2 ± …, left to right, for (batch, width) arena views; ``signs`` as
    :class:`blocks.library.Sum`'s ('+-': u1 − u2)."""
    return _chain_kernel("native_sum", y, inputs, [s == "+" for s in signs])


def product_kernel(y: np.ndarray, inputs: Sequence[np.ndarray], operations: str) -> NativeKernel:
    """y = u1 ∘ u2 ∘ …, left to right, ∘ a product (``*``) or a quotient (``/``), as
    :class:`blocks.library.Product` (``'*/'``: u1 / u2; a leading ``'/'`` starts from 1/u1)."""
    return _chain_kernel("native_product", y, inputs, [s == "*" for s in operations])


def extremum_kernel(y: np.ndarray, inputs: Sequence[np.ndarray], largest: bool) -> NativeKernel:
    """y = the element-wise minimum (or maximum, ``largest``) of the inputs, pairwise left to
    right as :class:`blocks.library.MinMax`'s np.minimum / np.maximum."""
    return _chain_kernel("native_extremum", y, inputs, [largest] * len(inputs))


def abs_kernel(y: np.ndarray, u: np.ndarray) -> NativeKernel:
    """y = ``|u|`` for (batch, width) views."""
    rows, width = y.shape
    job = _CopyJob(rows=rows, width=width, dst=_view(y, width), src=_view(u, width))
    return _kernel("native_abs", job, keep=(y, u))


def _per_element(value, rows: int, width: int) -> np.ndarray:
    """``value`` broadcast to a C-contiguous (rows, width) float64 array."""
    return _constant(np.broadcast_to(np.asarray(value, dtype=np.float64), (rows, width)))


_CRITERIA = {">=": 0, ">": 1, "!=0": 2}


def select_kernel(y, on, control, off, threshold, criterion: str) -> NativeKernel:
    """y = on where ``control`` passes ``criterion`` (">=", ">" the threshold, or "!=0"), else
    off, as :class:`blocks.library.Switch`; ``control`` (batch, 1) or (batch, width),
    ``threshold`` one number or one per row."""
    rows, width = y.shape
    control_width = control.shape[1]
    th = _constant(np.asarray(threshold, dtype=np.float64).reshape(-1))
    if th.size not in (1, rows) or control_width not in (1, width):
        raise ValueError(f"a threshold of {th.size} values or a control of width {control_width} "
                         f"for ({rows}, {width}) outputs")
    job = _SelectJob(rows=rows, width=width, control_width=control_width,
                     criterion=_CRITERIA[criterion], y=_view(y, width), on=_view(on, width),
                     control=_view(control, control_width), off=_view(off, width),
                     threshold=th.ctypes.data, threshold_step=0 if th.size == 1 else 1)
    return _kernel("native_select", job, keep=(th, y, on, control, off))


def rate_limit_kernels(y, u, previous, primed, lower, upper) -> tuple[NativeKernel, NativeKernel]:
    """(outputs, update) of :class:`blocks.library.RateLimiter`: y = clip(u − previous,
    lower, upper) + previous where primed, else u; then previous = y, primed = 1. The bounds
    (units of u per tick) broadcast to y and are nonzero (ValueError otherwise, as
    :func:`saturation_kernel`)."""
    rows, width = y.shape
    lo, hi = _per_element(lower, rows, width), _per_element(upper, rows, width)
    if np.any(lo == 0.0) or np.any(hi == 0.0):
        raise ValueError("a zero bound: numpy's clip gives a zero result either sign")
    job = _RateLimitJob(rows=rows, width=width, y=_view(y, width), u=_view(u, width),
                        previous=_view(previous, width), primed=_view(primed, 1),
                        lower=lo.ctypes.data, upper=hi.ctypes.data)
    keep = (lo, hi, y, u, previous, primed)
    return (_kernel("native_rate_limit", job, keep=keep),
            _kernel("native_rate_limit_update", job, keep=keep))


def quantize_kernel(y: np.ndarray, u: np.ndarray, interval) -> NativeKernel:
    """y = interval·rint(u / interval) for (batch, width) views, ``interval`` (units of u)
    broadcasting to them."""
    rows, width = y.shape
    q = _per_element(interval, rows, width)
    job = _QuantizeJob(rows=rows, width=width, y=_view(y, width), u=_view(u, width),
                       interval=q.ctypes.data)
    return _kernel("native_quantize", job, keep=(q, y, u))


def ramp_kernel(y: np.ndarray, T: float, start, slope, offset) -> NativeKernel:
    """A tick-reading kernel: y = offset + slope·max(t − start, 0) at t = k·T (``T`` the
    diagram's sample time, s; ``start`` s, ``slope`` units of y per s), the parameters
    broadcasting to y."""
    rows, width = y.shape
    parts = [_per_element(v, rows, width) for v in (start, slope, offset)]
    job = _RampJob(rows=rows, width=width, T=T, y=_view(y, width), start=parts[0].ctypes.data,
                   slope=parts[1].ctypes.data, offset=parts[2].ctypes.data)
    return _kernel("native_ramp", job, JOB_TICK, keep=(parts, y))


def pulse_kernel(y: np.ndarray, every: int, period: int, delay: int, high_ticks: int, high,
                 low) -> NativeKernel:
    """A tick-reading kernel of :class:`blocks.library.Pulse`: at the block's sample
    j = k // every, y = high if j ≥ delay and (j − delay) % period < high_ticks, else low
    (counts in samples; the levels broadcast to y)."""
    rows, width = y.shape
    levels = [_per_element(v, rows, width) for v in (high, low)]
    job = _PulseJob(rows=rows, width=width, every=every, period=period, delay=delay,
                    high_ticks=high_ticks, y=_view(y, width), high=levels[0].ctypes.data,
                    low=levels[1].ctypes.data)
    return _kernel("native_pulse", job, JOB_TICK, keep=(levels, y))


def interpolate_kernel(y, u, breakpoints, values, slopes, clip: bool) -> NativeKernel:
    """y = values[i] + slopes[i]·(u − breakpoints[i]) for u's segment i, as
    :class:`blocks.library.Lookup1D` (``clip``: the end values outside the breakpoints);
    ``values`` (1, n) or (batch, n), ``slopes`` (1, n − 1) or (batch, n − 1)."""
    rows, width = y.shape
    x = _constant(np.asarray(breakpoints, dtype=np.float64).reshape(-1))
    f = _constant(np.atleast_2d(values))
    s = _constant(np.atleast_2d(slopes))
    n = x.size
    if n < 2 or f.shape[1] != n or s.shape[1] != n - 1 or f.shape[0] not in (1, rows) \
            or s.shape[0] != f.shape[0]:
        raise ValueError(f"a table of {n} breakpoints, values {f.shape}, slopes {s.shape} for "
                         f"{rows} rows")
    job = _InterpolateJob(rows=rows, width=width, n=n, clip=int(bool(clip)), y=_view(y, width),
                          u=_view(u, width), x=x.ctypes.data, values=f.ctypes.data,
                          slopes=s.ctypes.data, per_row=int(f.shape[0] != 1))
    return _kernel("native_interpolate", job, keep=(x, f, s, y, u))


def row_copy_kernel(dst: np.ndarray, src: np.ndarray) -> NativeKernel:
    """dst = src for (batch, width) arena views."""
    rows, width = dst.shape
    job = _CopyJob(rows=rows, width=width, dst=_view(dst, width), src=_view(src, width))
    return _kernel("native_copy", job, keep=(dst, src))


def table_kernel(table: np.ndarray, every: int, outputs: Sequence[np.ndarray],
                 rows: np.ndarray | None, hold: bool = False) -> NativeKernel:
    """A tick-reading kernel copying row (k // every) % len(table) of ``table`` (its columns
    the outputs' side by side) into ``outputs`` ((batch, width) views) at ``rows`` (an index
    array, or None: every row), as a periodic trajectory source looks its samples up; with
    ``hold``, row min(k // every, len(table) − 1) instead (:func:`held_table_kernel`)."""
    table = _constant(table)
    widths = _constant([o.shape[1] for o in outputs], _LONG)
    if table.ndim != 2 or table.shape[1] != widths.sum():
        raise ValueError(f"the table has shape {table.shape}, the outputs {widths.sum()} columns")
    views = (_View * len(outputs))(*(_view(o, int(w)) for o, w in zip(outputs, widths)))
    index = None if rows is None else _constant(rows, _LONG)
    job = _TableJob(table=table.ctypes.data, cycle=len(table), columns=table.shape[1],
                    every=every, rows=outputs[0].shape[0] if index is None else len(index),
                    row_index=None if index is None else index.ctypes.data,
                    n_out=len(outputs), out=ctypes.addressof(views), widths=widths.ctypes.data)
    return _kernel("native_held_table" if hold else "native_table", job, JOB_TICK,
                   keep=(table, widths, views, index, outputs))


def held_table_kernel(table: np.ndarray, every: int, outputs: Sequence[np.ndarray],
                      rows: np.ndarray | None) -> NativeKernel:
    """As :func:`table_kernel`, but row min(k // every, len(table) − 1): a table of a time
    series that holds its last sample (:class:`blocks.library.Table`)."""
    return table_kernel(table, every, outputs, rows, hold=True)


def difference_kernels(y, u, previous, primed, dt: float) -> tuple[NativeKernel, NativeKernel]:
    """(outputs, update) of :class:`blocks.library.Differencer`: y = (u − previous)/dt·primed,
    then previous = u, primed = 1 (``dt`` in s)."""
    rows, width = y.shape
    job = _DifferenceJob(rows=rows, width=width, inv_dt=1.0 / dt, y=_view(y, width),
                         u=_view(u, width), previous=_view(previous, width), primed=_view(primed, 1))
    keep = (y, u, previous, primed)
    return _kernel("native_difference", job, keep=keep), _kernel("native_difference_update", job,
                                                                 keep=keep)


def square_sum_kernel(u, total, last, T: float, dt: float, start: float,
                      stop: float | None) -> NativeKernel:
    """A tick-reading kernel: last = Σ u_i² (left to right) per row, added to total at the ticks
    k with start ≤ k·T < stop (s, each less dt/2: a tick belongs to the window by its index);
    ``T`` the diagram's sample time, ``dt`` the block's, s."""
    rows, width = u.shape
    job = _SquareSumJob(rows=rows, width=width, T=T, half=0.5 * dt, start=start,
                        stop=0.0 if stop is None else stop, has_stop=stop is not None,
                        u=_view(u, width), total=_view(total, 1), last=_view(last, 1))
    return _kernel("native_square_sum", job, JOB_TICK, keep=(u, total, last))


def saturation_kernel(y: np.ndarray, u: np.ndarray, lower, upper) -> NativeKernel:
    """y = u clipped to [lower, upper] for (batch, width) views, the bounds (units of u) any
    shape that broadcasts to them, as :class:`blocks.library.Saturation`'s np.clip. No bound may
    be zero (ValueError): where u and a bound are zeros of opposite signs numpy's clip returns
    either zero by the arrays' layout, so only nonzero bounds fix every bit."""
    rows, width = y.shape
    lo, hi = (_constant(np.broadcast_to(b, (rows, width))) for b in (lower, upper))
    if np.any(lo == 0.0) or np.any(hi == 0.0):
        raise ValueError("a zero bound: numpy's clip gives a zero result either sign")
    job = _ClipJob(rows=rows, width=width, y=_view(y, width), u=_view(u, width),
                   lower=lo.ctypes.data, upper=hi.ctypes.data)
    return _kernel("native_clip", job, keep=(lo, hi, y, u))


def scale_kernel(y: np.ndarray, u: np.ndarray, k) -> NativeKernel:
    """y = u·k for (batch, width) views, as np.multiply(u, k, out=y), k broadcasting against
    them: one number, one per row ((batch, 1)), one per element ((width,)) or both
    ((batch, width))."""
    rows, width = y.shape
    k = _constant(np.atleast_2d(np.asarray(k, dtype=np.float64)))
    if k.ndim != 2 or k.shape[0] not in (1, rows) or k.shape[1] not in (1, width):
        raise ValueError(f"expected a gain that broadcasts to ({rows}, {width}), got {k.shape}")
    job = _ScaleJob(rows=rows, width=width, y=_view(y, width), u=_view(u, width),
                    k=k.ctypes.data, k_step=0 if k.shape[0] == 1 else k.shape[1],
                    k_col_step=0 if k.shape[1] == 1 else 1)
    return _kernel("native_scale", job, keep=(k, y, u))


def integrator_kernels(method: str, y, u, x, primed, dt: float,
                       gain: float) -> tuple[list[NativeKernel], list[NativeKernel]]:
    """(outputs, update) of :class:`blocks.library.Integrator` with rule ``method``: ``dt`` its
    sample time (s), ``gain`` the weight of u in y (s: dt backward, dt/2 trapezoidal), ``primed``
    its (batch, 1) state (None for forward)."""
    rows, width = y.shape
    job = _IntegratorJob(rows=rows, width=width, dt=dt, gain=gain, y=_view(y, width),
                         u=_view(u, width), x=_view(x, width),
                         primed=_View(0, 0) if primed is None else _view(primed, 1))
    keep = (y, u, x, primed)
    if method == "forward":
        return [row_copy_kernel(y, x)], [_kernel("native_integrate_forward", job, keep=keep)]
    return ([_kernel("native_integrate_outputs", job, keep=keep)],
            [_kernel("native_integrate_update", job, JOB_LONG, keep, int(method == "trapezoidal"))])


def native_kernels_of(op, part: str) -> list[NativeKernel]:
    """The C kernels doing ``op`` (a :mod:`blocks.core.ops` operation) where it stands in a
    block's ``part`` ("outputs" or "update"); TypeError for an operation this module has no C
    for (a bug: every operation of core has one)."""
    if isinstance(op, ops.Copy):
        return [row_copy_kernel(op.dst, op.src)]
    if isinstance(op, ops.SignedSum):
        return [sum_kernel(op.y, op.inputs, op.signs)]
    if isinstance(op, ops.Scale):
        return [scale_kernel(op.y, op.u, op.k)]
    if isinstance(op, ops.Clip):
        return [saturation_kernel(op.y, op.u, op.lower, op.upper)]
    if isinstance(op, ops.PeriodicTable):
        return [table_kernel(op.table, op.every, op.outputs, op.rows)]
    if isinstance(op, ops.WindowedSquareSum):
        return [square_sum_kernel(op.u, op.total, op.last, op.T, op.dt, op.start, op.stop)]
    if isinstance(op, ops.Difference):
        return [difference_kernels(op.y, op.u, op.previous, op.primed, op.dt)[part == "update"]]
    if isinstance(op, ops.Integrate):
        kernels = integrator_kernels(op.method, op.y, op.u, op.x, op.primed, op.dt, op.gain)
        return kernels[part == "update"]
    if isinstance(op, ops.Product):
        return [product_kernel(op.y, op.inputs, op.ops)]
    if isinstance(op, ops.Extremum):
        return [extremum_kernel(op.y, op.inputs, op.largest)]
    if isinstance(op, ops.Abs):
        return [abs_kernel(op.y, op.u)]
    if isinstance(op, ops.Select):
        return [select_kernel(op.y, op.on, op.control, op.off, op.threshold, op.criterion)]
    if isinstance(op, ops.RateLimit):
        kernels = rate_limit_kernels(op.y, op.u, op.previous, op.primed, op.lower, op.upper)
        return [kernels[part == "update"]]
    if isinstance(op, ops.Quantize):
        return [quantize_kernel(op.y, op.u, op.interval)]
    if isinstance(op, ops.HeldTable):
        return [held_table_kernel(op.table, op.every, op.outputs, op.rows)]
    if isinstance(op, ops.Ramp):
        return [ramp_kernel(op.y, op.T, op.start, op.slope, op.offset)]
    if isinstance(op, ops.PulseTrain):
        return [pulse_kernel(op.y, op.every, op.period, op.delay, op.high_ticks, op.high, op.low)]
    if isinstance(op, ops.Interpolate):
        return [interpolate_kernel(op.y, op.u, op.breakpoints, op.values, op.slopes, op.clip)]
    raise TypeError(f"no C kernel for the operation {type(op).__name__}")
