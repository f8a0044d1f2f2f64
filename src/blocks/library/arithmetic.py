"""Element-wise arithmetic beyond Gain and Sum: product and quotient, absolute value, minimum
and maximum."""
from __future__ import annotations

from functools import partial

import numpy as np

from ..core import Block, Param, ops, register


def _check_same_widths(ins: list[np.ndarray]) -> None:
    widths = {a.shape[1] for a in ins}
    if len(widths) > 1:
        raise ValueError(f"inputs have different widths {sorted(widths)}")


@register
class Product(Block):
    """y = u1 ∘ u2 ∘ …, element-wise and left to right, each ∘ a product or a quotient, as
    Simulink's Product with "Multiplication: Element-wise": ``ops: "*/"`` gives u1 / u2,
    ``"**"`` u1·u2, a leading '/' starts from 1/u1 (``"/"`` alone: 1/u). Units: the product of
    the inputs' units. A quotient by zero gives ±inf or NaN, which the run's finiteness check
    stops at (or freezes the row), naming the block."""

    replayable = True  # kernels read and write arena views only
    summary = "element-wise product and quotient of inputs (ops '*/')"
    ops = Param("**", kind="str", doc="one '*' (multiply) or '/' (divide) per input, e.g. '*/' "
                                      "for u1 / u2")
    width = Param(None, kind="int", optional=True, minimum=1,
                  doc="signal width (default: taken from the drivers)")

    def setup(self):
        if not self.ops or set(self.ops) - {"*", "/"}:
            raise self.param_error("ops", f"must be a string of '*' and '/', got {self.ops!r}")
        for i, op in enumerate(self.ops):
            self.add_input(f"u{i + 1}", self.width, like="u1" if i else None,
                           doc=f"input {i + 1} ({'factor' if op == '*' else 'divisor'})")
        self.add_output("y", self.width, like="u1", doc="product and quotient of the inputs")

    def init(self, ctx):
        ctx._ins = [getattr(ctx, f"u{i + 1}") for i in range(len(self.ops))]
        _check_same_widths(ctx._ins)

    def outputs(self, t, ctx):
        first, *rest = ctx._ins
        if self.ops[0] == "*":
            np.copyto(ctx.y, first)
        else:
            np.divide(1.0, first, out=ctx.y)
        for op, u in zip(self.ops[1:], rest):
            (np.multiply if op == "*" else np.divide)(ctx.y, u, out=ctx.y)

    def kernels(self, ctx):
        if self.ops not in ("**", "*/"):
            return None, None
        ufunc = np.multiply if self.ops == "**" else np.divide
        return [partial(ufunc, *ctx._ins, ctx.y)], None

    def tick_ops(self, ctx):
        return [ops.Product(ctx.y, ctx._ins, self.ops)], None


@register
class Abs(Block):
    """y = ``|u|``, element-wise (units of u)."""

    replayable = True  # kernels read and write arena views only
    summary = "absolute value"
    width = Param(None, kind="int", optional=True, minimum=1,
                  doc="signal width (default: taken from the driver)")

    def setup(self):
        self.add_input("u", self.width, doc="input")
        self.add_output("y", self.width, like="u", doc="|u|, units of u")

    def kernels(self, ctx):
        return [partial(np.absolute, ctx.u, ctx.y)], None

    def outputs(self, t, ctx):
        np.absolute(ctx.u, out=ctx.y)

    def tick_ops(self, ctx):
        return [ops.Abs(ctx.y, ctx.u)], None


@register
class MinMax(Block):
    """The minimum or maximum, as Simulink's MinMax: of several inputs element by element
    (``count: 2`` or more; y as wide as each), or of one input's elements (``count: 1``; y
    one value). Units of the inputs. A NaN anywhere among the compared values gives NaN.
    The compiled form (several inputs) gives numpy's bits, the second operand of a tie
    included (min(+0.0, −0.0) is −0.0, min(−0.0, +0.0) is +0.0); one input's reduction stays
    numpy's, whose order of comparisons is its own."""

    replayable = True  # kernels read and write arena views only
    summary = "element-wise minimum or maximum of inputs, or of one input's elements"
    function = Param("min", kind="choice", choices=("min", "max"), doc="min or max")
    count = Param(2, kind="int", minimum=1,
                  doc="number of inputs (1: over the elements of one input)")
    width = Param(None, kind="int", optional=True, minimum=1,
                  doc="input width (default: taken from the drivers)")

    def setup(self):
        for i in range(self.count):
            self.add_input(f"u{i + 1}", self.width, like="u1" if i else None, doc=f"input {i + 1}")
        if self.count == 1:
            self.add_output("y", 1, doc=f"the {self.function} of u1's elements")
        else:
            self.add_output("y", self.width, like="u1", doc=f"element-wise {self.function}")

    def init(self, ctx):
        ctx._ins = [getattr(ctx, f"u{i + 1}") for i in range(self.count)]
        _check_same_widths(ctx._ins)
        ctx._pairwise = np.minimum if self.function == "min" else np.maximum
        ctx._reduce = np.min if self.function == "min" else np.max

    def outputs(self, t, ctx):
        if self.count == 1:
            ctx._reduce(ctx.u1, axis=1, keepdims=True, out=ctx.y)
            return
        ctx._pairwise(ctx._ins[0], ctx._ins[1], out=ctx.y)
        for u in ctx._ins[2:]:
            ctx._pairwise(ctx.y, u, out=ctx.y)

    def kernels(self, ctx):
        if self.count != 2:
            return None, None
        # out by keyword: numpy deprecates a third positional argument of minimum and maximum
        return [partial(ctx._pairwise, ctx.u1, ctx.u2, out=ctx.y)], None

    def tick_ops(self, ctx):
        if self.count == 1:
            return None, None
        return [ops.Extremum(ctx.y, ctx._ins, self.function == "max")], None
