"""Memoryless maths: gain, sum, mux/demux, saturation."""
from __future__ import annotations

from functools import partial

import numpy as np

from ..core import Block, Param, ops, register
from ..core.params import PerRow, check_row_counts, row_array, row_items


def matmul_into(batch: int):
    """np.dot is ~2x faster than np.matmul on tiny arrays but needs a C-contiguous ``out``,
    which arena views only are for batch 1."""
    return np.dot if batch == 1 else np.matmul


def _rows(*arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    """Batch 1: the arrays' one row, a 1-D view (numpy's small-array calls cost a few per cent
    less on 1-D arrays than on (1, n) ones); otherwise the arrays themselves."""
    return tuple(a[0] for a in arrays) if all(a.shape[0] == 1 for a in arrays) else arrays


def matmul_kernel(a: np.ndarray, b: np.ndarray, out: np.ndarray, batch: int):
    """A zero-argument kernel out = a @ b. For batch 1 the array's own ``dot`` method: the
    function np.dot pays numpy's ``__array_function__`` dispatch on every call (about a third
    of its cost on the tiny arrays of a block diagram)."""
    if batch != 1:
        return partial(np.matmul, a, b, out)
    a, out = _rows(a, out)
    return partial(a.dot, b, out)


def ufunc_kernel(ufunc, *arrays: np.ndarray):
    """A zero-argument kernel ``ufunc(*inputs, out)`` on (batch, n) arena views."""
    return partial(ufunc, *_rows(*arrays))


def copy_kernel(dst: np.ndarray, src: np.ndarray):
    """A zero-argument kernel dst[...] = src: the array's own ``__setitem__`` skips the
    ``__array_function__`` dispatch np.copyto pays (a few times cheaper on tiny arrays)."""
    dst, src = _rows(dst, src)
    return partial(dst.__setitem__, Ellipsis, src)


@register
class Gain(Block):
    """y = K·u, as Simulink's Gain: a scalar K scales every element, a 1-D K (n values) scales
    an n-wide input element by element, a 2-D K (m×n) multiplies it as a matrix."""

    replayable = True  # kernels read and write arena views and scratch only
    summary = "scalar, element-wise or matrix gain"
    K = Param(kind="array", ndim=(0, 1, 2), per_row=True,
              doc="gain: a scalar, n values (element-wise on an n-wide input) or an m×n matrix "
                  "(a row vector is [[...]])")
    example_params = {"K": 2.0}
    width = Param(None, kind="int", optional=True, minimum=1,
                  doc="input width for a scalar K (default: taken from the driver)")

    def setup(self):
        gains = row_items(self.K)
        shapes = {np.shape(k) for k in gains}
        if len(shapes) > 1:
            raise self.param_error("K", f"per-row gains must all have one shape, got {sorted(shapes)}")
        K = np.asarray(gains[0])
        if K.size == 0:
            raise self.param_error("K", f"is empty (shape {K.shape}); give a number, n values "
                                        f"(element-wise) or an m×n matrix")
        if K.ndim == 0:
            self.add_input("u", self.width, doc="input")
            self.add_output("y", self.width, like="u", doc="K·u")
        else:
            columns = K.shape[-1]
            if self.width is not None and self.width != columns:
                what = f"{columns} columns" if K.ndim == 2 else f"{columns} values (element-wise)"
                raise self.param_error("K", f"has {what} but width is {self.width}")
            self.add_input("u", columns, width_param="K", doc="input")
            self.add_output("y", K.shape[0], doc="K·u")
        # one gain: a scalar, (n,) or (m, n); per row: (batch, 1), (batch, n) or (batch, m, n)
        self._K = (np.stack([k if K.ndim else np.reshape(k, 1) for k in gains])
                   if isinstance(self.K, PerRow) else K)
        self._per_row = isinstance(self.K, PerRow)
        self._matrix = K.ndim == 2

    def init(self, ctx):
        if self._matrix and self._per_row:
            ctx._KT = np.ascontiguousarray(self._K.transpose(0, 2, 1))
            ctx._mul = _rowwise_matmul
        elif self._matrix:
            ctx._KT = np.ascontiguousarray(self._K.T)
            ctx._mul = matmul_into(ctx.batch)
        else:  # scalar or element-wise, one or per row: a product per element
            ctx._KT = self._K if self._K.ndim else float(self._K)
            ctx._mul = np.multiply

    def outputs(self, t, ctx):
        ctx._mul(ctx.u, ctx._KT, out=ctx.y)

    def kernels(self, ctx):
        if ctx._mul is np.dot:  # one (m, n) gain, batch 1
            return [matmul_kernel(ctx.u, ctx._KT, ctx.y, ctx.batch)], None
        return [partial(ctx._mul, ctx.u, ctx._KT, ctx.y)], None

    def tick_ops(self, ctx):
        # a scalar or element-wise gain (one or per row) is one product per element, as
        # np.multiply; a matrix gain stays numpy's (BLAS or numpy's own loops sum in an order
        # that is theirs, so no other loop could promise its bits)
        if ctx._mul is not np.multiply:
            return None, None
        return [ops.Scale(ctx.y, ctx.u, ctx._KT)], None


def _rowwise_matmul(u, KT, out):
    """out[b] = u[b] @ KT[b]: each batch row with its own gain."""
    np.copyto(out, np.matmul(u[:, None, :], KT)[:, 0, :])


@register
class Sum(Block):
    """y = ±u1 ± u2 ± …, signs from a string such as '+-'."""

    replayable = True  # kernels read and write arena views and scratch only
    summary = "signed sum of inputs"
    signs = Param("++", kind="str", doc="one '+' or '-' per input, e.g. '+-' for u1 - u2")
    width = Param(None, kind="int", optional=True, minimum=1,
                  doc="signal width (default: taken from the drivers)")

    def setup(self):
        if not self.signs or set(self.signs) - {"+", "-"}:
            raise self.param_error("signs", f"must be a string of '+' and '-', got {self.signs!r}")
        for i in range(len(self.signs)):
            self.add_input(f"u{i + 1}", self.width, like="u1" if i else None,
                           doc=f"input {i + 1} ({self.signs[i]})")
        self.add_output("y", self.width, like="u1", doc="signed sum")

    def init(self, ctx):
        ins = [getattr(ctx, f"u{i + 1}") for i in range(len(self.signs))]
        widths = {a.shape[1] for a in ins}
        if len(widths) > 1:
            raise ValueError(f"inputs have different widths {sorted(widths)}")
        ctx._ins = ins
        s = self.signs
        # the common two-input cases as one ufunc call
        if s in ("++", "+-"):
            ctx._ufunc = np.add if s == "++" else np.subtract
            ctx._u1, ctx._u2 = ins
        else:
            ctx._ufunc = None

            def general(y, ins=ins, signs=s):
                if signs[0] == "+":
                    np.copyto(y, ins[0])
                else:
                    np.negative(ins[0], out=y)
                for sign, u in zip(signs[1:], ins[1:]):
                    (np.add if sign == "+" else np.subtract)(y, u, out=y)
            ctx._general = general

    def outputs(self, t, ctx):
        if ctx._ufunc is not None:
            ctx._ufunc(ctx._u1, ctx._u2, out=ctx.y)
        else:
            ctx._general(ctx.y)

    def kernels(self, ctx):
        if ctx._ufunc is None:
            return None, None
        return [ufunc_kernel(ctx._ufunc, ctx._u1, ctx._u2, ctx.y)], None

    def tick_ops(self, ctx):
        return [ops.SignedSum(ctx.y, ctx._ins, self.signs)], None


@register
class Mux(Block):
    """Concatenate inputs u1, u2, … (widths given) into one vector y."""

    summary = "concatenate vectors"
    widths = Param(kind="int_list", doc="width of each input, e.g. [3, 3]")
    example_params = {"widths": [2, 3]}

    def setup(self):
        if not self.widths or 0 in self.widths:
            raise self.param_error("widths", "needs at least one positive width")
        for i, w in enumerate(self.widths):
            self.add_input(f"u{i + 1}", w, doc=f"part {i + 1}")
        self.add_output("y", sum(self.widths), doc="concatenation")

    def init(self, ctx):
        edges = np.cumsum((0,) + self.widths)
        ctx._pairs = [(ctx.y[:, a:b], getattr(ctx, f"u{i + 1}"))
                       for i, (a, b) in enumerate(zip(edges[:-1], edges[1:]))]

    def outputs(self, t, ctx):
        for dst, src in ctx._pairs:
            np.copyto(dst, src)

    def kernels(self, ctx):
        return [copy_kernel(dst, src) for dst, src in ctx._pairs], None

    def tick_ops(self, ctx):  # one per kernel
        return [ops.Copy(dst, src) for dst, src in ctx._pairs], None


@register
class Demux(Block):
    """Split a vector u into parts y1, y2, … of the given widths."""

    summary = "split a vector"
    widths = Param(kind="int_list", doc="width of each output, e.g. [3, 3]")
    example_params = {"widths": [2, 3]}

    def setup(self):
        if not self.widths or 0 in self.widths:
            raise self.param_error("widths", "needs at least one positive width")
        self.add_input("u", sum(self.widths), doc="vector to split")
        for i, w in enumerate(self.widths):
            self.add_output(f"y{i + 1}", w, doc=f"part {i + 1}")

    def init(self, ctx):
        edges = np.cumsum((0,) + self.widths)
        ctx._pairs = [(getattr(ctx, f"y{i + 1}"), ctx.u[:, a:b])
                       for i, (a, b) in enumerate(zip(edges[:-1], edges[1:]))]

    def outputs(self, t, ctx):
        for dst, src in ctx._pairs:
            np.copyto(dst, src)

    def kernels(self, ctx):
        return [copy_kernel(dst, src) for dst, src in ctx._pairs], None

    def tick_ops(self, ctx):  # one per kernel
        return [ops.Copy(dst, src) for dst, src in ctx._pairs], None


@register
class Saturation(Block):
    """y = min(max(u, lower), upper), element-wise."""

    summary = "clip to bounds"
    lower = Param(-1.0, kind="array", ndim=(0, 1), per_row=True, doc="lower bound")
    upper = Param(1.0, kind="array", ndim=(0, 1), per_row=True, doc="upper bound")

    def setup(self):
        check_row_counts(self, ("lower", "upper"))
        lower, upper = row_array(self, "lower"), row_array(self, "upper")  # (w,) or (batch, w)
        sizes = {lower.shape[-1], upper.shape[-1]} - {1}
        if len(sizes) > 1:
            raise self.param_error("upper", f"has {upper.shape[-1]} elements but 'lower' has "
                                   f"{lower.shape[-1]}")
        # the counts (check_row_counts) and the widths agree, so the bounds broadcast
        self._lower, self._upper = np.broadcast_arrays(lower, upper)
        if np.any(self._lower > self._upper):
            raise self.param_error("upper", "must be >= lower")
        # vector bounds fix the width, so a mismatch is found when the diagram is built
        self.add_input("u", sizes.pop() if sizes else None, doc="input")
        self.add_output("y", like="u", doc="clipped input")

    def outputs(self, t, ctx):
        np.clip(ctx.u, self._lower, self._upper, out=ctx.y)

    def tick_ops(self, ctx):
        # nonzero bounds only: with a zero bound, an input zero of the other sign comes out of
        # np.clip as either zero by the arrays' layout (numpy 2.4: -0.0 clipped below 0.0
        # stays -0.0 with scalar bounds and becomes 0.0 with vector ones), which no one loop
        # matches
        if np.any(self._lower == 0.0) or np.any(self._upper == 0.0):
            return None, None
        return [ops.Clip(ctx.y, ctx.u, self._lower, self._upper)], None
