"""A quiet progress line on stderr for runs that take longer than about a second."""
from __future__ import annotations

import sys
import time


class Progress:
    """Prints ``label  37% 1184/3200 steps  0.9 s, ~1.6 s left`` on one line, only once a run has
    lasted ``after`` seconds, at most ten times a second. ``enabled=None`` means: when stderr is a
    terminal."""

    def __init__(self, total: int, label: str = "run", *, enabled: bool | None = None,
                 after: float = 1.0, stream=None, unit: str = "steps"):
        self.total = max(int(total), 1)
        self.label = label
        self.unit = unit
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else bool(enabled)
        self.after = after
        self.start = time.perf_counter()
        self._last = 0.0
        self._shown = False

    def update(self, done: int) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        elapsed = now - self.start
        if elapsed < self.after or now - self._last < 0.1:
            return
        self._last = now
        left = elapsed * (self.total - done) / max(done, 1)
        pct = 100.0 * done / self.total
        self.stream.write(f"\r{self.label}  {pct:3.0f}% {done}/{self.total} {self.unit}  "
                          f"{elapsed:.1f} s, ~{left:.1f} s left ")
        self.stream.flush()
        self._shown = True

    def close(self) -> None:
        if self._shown:
            elapsed = time.perf_counter() - self.start
            self.stream.write(f"\r{self.label}  100% {self.total}/{self.total} {self.unit}  "
                              f"{elapsed:.1f} s{' ' * 16}\n")
            self.stream.flush()
