"""Exceptions that carry the place of the problem: block, port, parameter, YAML file/line/column."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SourceLocation:
    """A place in a diagram file (1-based line and column, as editors show them). ``within``:
    for a file read as a subsystem, where it was included, innermost first ("subsystem 'ctl'
    at scheme_a.yaml:12:3"), so that a message names the chain of files."""

    file: str | None = None
    line: int | None = None
    column: int | None = None
    within: tuple[str, ...] = ()

    def __str__(self) -> str:
        parts = [self.file or "<diagram>"]
        if self.line is not None:
            parts.append(str(self.line))
            if self.column is not None:
                parts.append(str(self.column))
        chain = f" (in {', in '.join(self.within)})" if self.within else ""
        return ":".join(parts) + chain


class BlocksError(Exception):
    """Base class of every error this package raises on purpose."""


class DiagramError(BlocksError, ValueError):
    """A diagram is malformed: names the block, port or parameter and, if known, the file location."""

    def __init__(self, message: str, *, block: str | None = None, port: str | None = None,
                 param: str | None = None, location: SourceLocation | None = None):
        self.message = message
        self.block = block
        self.port = port
        self.param = param
        self.location = location
        super().__init__(str(self))

    def __str__(self) -> str:
        where = []
        if self.block is not None:
            where.append(f"block '{self.block}'")
        if self.port is not None:
            where.append(f"port '{self.port}'")
        if self.param is not None:
            where.append(f"parameter '{self.param}'")
        text = (", ".join(where) + ": " if where else "") + self.message
        return f"{self.location}: {text}" if self.location is not None else text

    def at(self, location: SourceLocation | None) -> "DiagramError":
        """The same error with a location filled in (if it had none)."""
        if self.location is not None or location is None:
            return self
        return DiagramError(self.message, block=self.block, port=self.port, param=self.param,
                            location=location)


class DivergenceError(BlocksError, RuntimeError):
    """A simulation produced a non-finite or out-of-bounds value and was stopped.

    ``results`` holds everything recorded up to and including the offending tick.
    """

    def __init__(self, message: str, *, block: str, signal: str, time: float, batch_index: int,
                 value: float, results=None):
        self.block = block
        self.signal = signal
        self.time = time
        self.batch_index = batch_index
        self.value = value
        self.results = results
        super().__init__(message)


class RunStopped(BlocksError):
    """A run was asked to stop (its ``stop`` event was set, e.g. by a sweep whose user pressed
    Ctrl-C while this run was on another thread); clock and record are in step where it ended."""


class RunTerminated(BlocksError):
    """A block ended the run normally (an FMU's terminateSimulation, a stop condition).

    Raised from a block's ``update`` at tick k, after it has updated the rows that go on:
    ticks 0 … k are kept, the run's status is ``terminated``. ``rows`` are the batch rows
    that end (None: every row); in a batch the others go on and an ended row is frozen after
    tick k: its recorded signals keep their tick-k values, as a diverged row's do. ``time`` (s) is when the block ended, for the message.
    """

    def __init__(self, message: str, *, block: str, time: float, rows=None):
        self.block = block
        self.time = time
        self.rows = None if rows is None else [int(r) for r in rows]
        super().__init__(message)


class SimulationError(BlocksError, RuntimeError):
    """A block failed while the diagram was running (wraps the original exception)."""
