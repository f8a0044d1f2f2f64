"""Run settings a diagram carries (duration, seed, batch), checked once for Python and files alike.

The CLI and the Python API call these same functions, so a setting accepted or refused by one
is accepted or refused by the other, with the same message.
"""
from __future__ import annotations

import math
import numbers
from typing import Any, Sequence

from .errors import DiagramError

SEED_LIMIT = 2 ** 64  # seeds are unsigned 64-bit integers: they travel to C, FMUs and JSON
_WHOLE = 1e-9  # relative slack on duration / T, for round-off in decimal sample times


def check_seed(seed: Any, batch: int | None = None, *, location=None) -> list[int] | int:
    """A seed (int) or one seed per batch row (list of ints), each an integer in [0, 2**64).

    Refuses -1, 1.7, "3", True and 2**70 with a DiagramError. With ``batch``, a list must have
    one seed per row. Returns an int or a list of ints."""
    def one(value):
        if isinstance(value, bool) or not isinstance(value, numbers.Integral) \
                or not 0 <= int(value) < SEED_LIMIT:
            whole = "" if value is seed else f" in {seed!r}"
            raise DiagramError(f"'seed' must be a non-negative integer below 2**64 (or a list of "
                               f"them, one per batch row), got {value!r}{whole}", location=location)
        return int(value)

    if isinstance(seed, (list, tuple)) or (hasattr(seed, "ndim") and getattr(seed, "ndim") == 1):
        seeds = [one(s) for s in seed]
        if not seeds:
            raise DiagramError("'seed' as a list needs one seed per batch row, got none",
                               location=location)
        if batch is not None and len(seeds) != batch:
            raise DiagramError(f"got {len(seeds)} seeds for a batch of {batch} (give one seed, "
                               f"or one per batch row)", location=location)
        return seeds
    return one(seed.item() if hasattr(seed, "item") and getattr(seed, "ndim", 1) == 0 else seed)


def seeds_per_row(seed: int | Sequence[int], batch: int) -> list[int]:
    """The checked seed of every batch row (one int is used by every row)."""
    checked = check_seed(seed, batch)
    return list(checked) if isinstance(checked, list) else [checked] * batch


def check_batch(batch: Any, *, location=None) -> int:
    """The number of configurations run side by side: a positive integer."""
    if isinstance(batch, bool) or not isinstance(batch, numbers.Integral) or batch < 1:
        raise DiagramError(f"batch must be a positive integer, got {batch!r}", location=location)
    return int(batch)


def steps_for(duration: Any, T: float, *, what: str = "duration", location=None) -> int:
    """The number of ticks in ``duration`` (s) at sample time ``T`` (s).

    A run of n ticks records t = 0, T, …, (n − 1)·T; the end time n·T = duration is the next
    tick, not included. The duration must be a positive, finite whole number of samples
    (within a relative 1e-9, for decimal round-off such as 8.0 / 0.005)."""
    if isinstance(duration, bool) or not isinstance(duration, numbers.Real):
        raise DiagramError(f"{what} must be a positive number of seconds, got {duration!r}",
                           location=location)
    duration = float(duration)
    if not (math.isfinite(duration) and duration > 0):
        raise DiagramError(f"{what} must be a positive number of seconds, got {duration:g}",
                           location=location)
    samples = duration / T
    n = round(samples)
    if n < 1:
        raise DiagramError(f"a {what} of {duration:g} s is less than one sample (T = {T:g} s)",
                           location=location)
    if abs(samples - n) > _WHOLE * max(samples, 1.0):
        lo, hi = math.floor(samples) * T, math.ceil(samples) * T
        raise DiagramError(f"a {what} of {duration:g} s is not a whole number of samples of "
                           f"T = {T:g} s ({samples:.6g} samples); use {lo:g} or {hi:g}",
                           location=location)
    return int(n)


__all__ = ["SEED_LIMIT", "check_seed", "seeds_per_row", "check_batch", "steps_for"]
