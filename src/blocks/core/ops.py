"""A block's tick as primitive operations on its arena views: a declared interface for loops
that run ticks outside Python.

A block may describe what its numpy ``outputs``/``update`` (or their kernels) do as a short
list of these operations (:meth:`Block.tick_ops <blocks.core.block.Block.tick_ops>`). Core
never runs them; an engine that runs whole ticks in another language does (the compiled
engine's native tick loop, :mod:`blocks.codegen.native_kernels`), and must give the bits the
numpy code gives: each operation below states the IEEE operations and their order. Every array
is a (batch, width) float64 view of the run's arena unless said otherwise, read or written in
place; nothing here imports an engine.

A block gives ``(outputs, update)`` lists: an operation in the first is run where the block's
outputs are computed, in the second where its state is updated. Most operations are one or the
other; :class:`Difference` and :class:`Integrate` have both parts, and the list they are in
says which part runs.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

__all__ = ["Copy", "SignedSum", "Scale", "Clip", "Difference", "Integrate", "PeriodicTable",
           "WindowedSquareSum", "Product", "Abs", "Select", "RateLimit", "Quantize", "HeldTable",
           "Ramp", "PulseTrain", "Interpolate", "Extremum", "Op"]


@dataclass(frozen=True, eq=False)
class Copy:
    """dst = src."""

    dst: np.ndarray
    src: np.ndarray


@dataclass(frozen=True, eq=False)
class SignedSum:
    """y = ±u1 ± u2 ± …, added left to right; ``signs`` one '+' or '-' per input."""

    y: np.ndarray
    inputs: Sequence[np.ndarray]
    signs: str


@dataclass(frozen=True, eq=False)
class Scale:
    """y = u·k, one product per element (np.multiply(u, k, out=y)); ``k`` broadcasts to y:
    one number, one per row ((batch, 1)), one per element ((width,)) or both."""

    y: np.ndarray
    u: np.ndarray
    k: np.ndarray


@dataclass(frozen=True, eq=False)
class Clip:
    """y = min(max(u, lower), upper) element-wise (np.clip), the bounds broadcasting to y and
    none of them zero (np.clip's result for a zero of the other sign is not fixed)."""

    y: np.ndarray
    u: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


@dataclass(frozen=True, eq=False)
class Difference:
    """The backward difference: outputs y = (u − previous)·(1/dt)·primed; update previous = u,
    primed = 1. ``primed`` is (batch, 1), ``dt`` in s."""

    y: np.ndarray
    u: np.ndarray
    previous: np.ndarray
    primed: np.ndarray
    dt: float


@dataclass(frozen=True, eq=False)
class Integrate:
    """A discrete integrator's tick for rule ``method`` (:class:`blocks.library.Integrator`):
    outputs (forward: y = x; otherwise y = (gain·primed)·u + x), then the
    update (forward: x = x + dt·u; backward: x = y; trapezoidal: x = y + gain·u; then primed
    = 1). ``gain`` is 0, dt or dt/2 (s), ``primed`` (batch, 1) or None (forward)."""

    method: str
    y: np.ndarray
    u: np.ndarray
    x: np.ndarray
    primed: np.ndarray | None
    dt: float
    gain: float


@dataclass(frozen=True, eq=False)
class PeriodicTable:
    """At tick k, row (k // every) % len(table) of ``table`` (its columns the outputs' side by
    side) into ``outputs`` at ``rows`` (an index array, or None: every row)."""

    table: np.ndarray
    every: int
    outputs: Sequence[np.ndarray]
    rows: np.ndarray | None


@dataclass(frozen=True, eq=False)
class WindowedSquareSum:
    """At tick k (t = k·T): last = Σ u_i² per row, left to right; added to ``total`` where
    start − dt/2 ≤ t < stop − dt/2 (``stop`` None: no end). ``T``, ``dt``, ``start``, ``stop``
    in s; ``total`` and ``last`` are (batch, 1)."""

    u: np.ndarray
    total: np.ndarray
    last: np.ndarray
    T: float
    dt: float
    start: float
    stop: float | None


@dataclass(frozen=True, eq=False)
class Product:
    """y = u1 ∘ u2 ∘ …, left to right, each ∘ a product or a quotient: ``ops`` one '*' or '/'
    per input; a leading '/' starts from 1/u1 (np.divide(1.0, u1)), a leading '*' from u1."""

    y: np.ndarray
    inputs: Sequence[np.ndarray]
    ops: str


@dataclass(frozen=True, eq=False)
class Extremum:
    """y = the minimum (``largest`` False) or maximum of the inputs element-wise, pairwise left
    to right as np.minimum / np.maximum: a NaN operand gives NaN, and of two equal operands
    (+0.0 and −0.0) the second (what numpy's loops give on x86-64, which numpy does not
    document; tests/library/test_nonlinear_blocks.py checks it where the suite runs)."""

    y: np.ndarray
    inputs: Sequence[np.ndarray]
    largest: bool


@dataclass(frozen=True, eq=False)
class Abs:
    """y = ``|u|`` (np.absolute: the sign bit cleared)."""

    y: np.ndarray
    u: np.ndarray


@dataclass(frozen=True, eq=False)
class Select:
    """y = on where the control passes, else off (copies): ``criterion`` ">=" (control >=
    threshold), ">" (control > threshold) or "!=0" (control != 0; NaN passes). ``control`` is
    (batch, 1) or (batch, width); ``threshold`` broadcasts to it: (1, 1) or (batch, 1)."""

    y: np.ndarray
    on: np.ndarray
    control: np.ndarray
    off: np.ndarray
    threshold: np.ndarray
    criterion: str


@dataclass(frozen=True, eq=False)
class RateLimit:
    """A rate limiter's tick: outputs y = clip(u − previous, lower, upper) + previous where
    primed, y = u where not (np.clip, then np.add; bounds nonzero, lower < 0 < upper, units of u
    per tick, broadcasting to y); update previous = y, primed = 1. ``primed`` is (batch, 1)."""

    y: np.ndarray
    u: np.ndarray
    previous: np.ndarray
    primed: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


@dataclass(frozen=True, eq=False)
class Quantize:
    """y = interval·rint(u / interval): u/interval, rounded half to even (np.rint), times
    interval; ``interval`` > 0 broadcasts to y."""

    y: np.ndarray
    u: np.ndarray
    interval: np.ndarray


@dataclass(frozen=True, eq=False)
class HeldTable:
    """At tick k, row min(k // every, len(table) − 1) of ``table`` (its columns the outputs'
    side by side) into ``outputs`` at ``rows`` (an index array, or None: every row): a table
    that holds its last row for ever."""

    table: np.ndarray
    every: int
    outputs: Sequence[np.ndarray]
    rows: np.ndarray | None


@dataclass(frozen=True, eq=False)
class Ramp:
    """At tick k (t = k·T, s): d = t − start, d = d if d > 0 else 0, y = offset + slope·d;
    ``start`` (s), ``slope`` (units of y per s) and ``offset`` broadcast to y."""

    y: np.ndarray
    T: float
    start: np.ndarray
    slope: np.ndarray
    offset: np.ndarray


@dataclass(frozen=True, eq=False)
class PulseTrain:
    """At tick k, with j = k // every the block's own sample: y = high if j ≥ delay and
    (j − delay) % period < high_ticks, else low (copies; ``period``, ``delay`` and
    ``high_ticks`` in samples, the levels broadcasting to y)."""

    y: np.ndarray
    every: int
    period: int
    delay: int
    high_ticks: int
    high: np.ndarray
    low: np.ndarray


@dataclass(frozen=True, eq=False)
class Interpolate:
    """y = values[i] + slopes[i]·(u − breakpoints[i]) element-wise, i the segment of u: the
    number of breakpoints ≤ u less one (np.searchsorted(side="right") − 1; NaN counts as above
    all), clipped to 0 … n − 2. With ``clip``, u ≤ breakpoints[0] gives values[0] and u ≥
    breakpoints[-1] gives values[-1]. ``values`` and ``slopes`` are (1, n) and (1, n − 1), or
    one row per batch row."""

    y: np.ndarray
    u: np.ndarray
    breakpoints: np.ndarray
    values: np.ndarray
    slopes: np.ndarray
    clip: bool


Op = (Copy | SignedSum | Scale | Clip | Difference | Integrate | PeriodicTable | WindowedSquareSum
      | Product | Abs | Select | RateLimit | Quantize | HeldTable | Ramp | PulseTrain
      | Interpolate | Extremum)
