"""What a sweep varies: axes from ``--grid``, a ``sweep:`` section or a CSV list of configurations.

An axis is a name as the user writes it (``nn.eta``, ``seed``, ``plant.payload_mass``) and its
values. Value syntax (``--grid NAME=VALUES`` or ``grid: {NAME: VALUES}``):

- ``logspace(a, b, n)``: n values from 10^a to 10^b, spaced evenly in log
- ``linspace(a, b, n)``: n values from a to b
- ``a:b`` or ``a:b:step``: the integers of Python's ``range(a, b[, step])`` (``0:10`` is 0…9)
- ``v1, v2, …``: the values given; each is read as YAML, so ``[5, 5, 0], [0, 0, 0]`` is two vectors
- in a ``sweep:`` section, a YAML list gives the values too.
"""
from __future__ import annotations

import csv
import itertools
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import DiagramError, SourceLocation
from ..io.located_yaml import load_located
from ..io.spec import _plain

_CALL = re.compile(r"^\s*(logspace|linspace)\s*\((.*)\)\s*$")
_RANGE = re.compile(r"^\s*(-?\d+)\s*:\s*(-?\d+)\s*(?::\s*(-?\d+)\s*)?$")


@dataclass(frozen=True)
class Axis:
    """One swept quantity: its name as given (``block.param``, ``seed``, ``T``...) and values."""

    name: str
    values: tuple

    def __len__(self) -> int:
        return len(self.values)


def parse_values(text: str, where: str) -> tuple:
    """The values of one axis from its text (see the module doc); DiagramError naming ``where``."""
    loc = SourceLocation(where)
    call = _CALL.match(text)
    if call:
        fn, args = call.groups()
        try:
            a, b, n = (float(x) for x in args.split(","))
        except ValueError:
            raise DiagramError(f"{fn} takes three numbers (start, stop, count), got {args!r}",
                               location=loc) from None
        if n != int(n) or n < 1 or not (math.isfinite(a) and math.isfinite(b)):
            raise DiagramError(f"{fn}: the count must be a positive integer and the ends finite",
                               location=loc)
        values = np.logspace(a, b, int(n)) if fn == "logspace" else np.linspace(a, b, int(n))
        return tuple(float(v) for v in values)
    rng = _RANGE.match(text)
    if rng:
        start, stop, step = (int(g) if g is not None else None for g in rng.groups())
        if step == 0:
            raise DiagramError("a range step cannot be 0", location=loc)
        values = tuple(range(start, stop, step or 1))
        if not values:
            raise DiagramError(f"the range {text!r} is empty (it is Python's range: 0:10 is 0…9)",
                               location=loc)
        return values
    try:
        parsed = _plain(load_located(f"[{text}]", where))
    except (DiagramError, ValueError, RecursionError):
        raise DiagramError(f"cannot read the values {text!r}; write logspace(a, b, n), "
                           f"linspace(a, b, n), a:b or v1, v2, ...", location=loc) from None
    if not parsed or any(v is None for v in parsed):
        raise DiagramError(f"no values in {text!r}", location=loc)
    return tuple(parsed)


def parse_grid_option(text: str) -> Axis:
    """``NAME=VALUES`` from the command line."""
    name, sep, values = text.partition("=")
    if not sep or not name.strip():
        raise DiagramError("a grid axis is written NAME=VALUES, e.g. nn.eta=logspace(-3,-0.5,30)",
                           location=SourceLocation(f"--grid {text}"))
    return Axis(name.strip(), parse_values(values, f"--grid {text}"))


def axes_from_section(section: dict[str, Any] | None, file: str) -> list[Axis]:
    """The axes of a diagram's ``sweep: {grid: {...}}`` section."""
    grid = (section or {}).get("grid") or {}
    if not isinstance(grid, dict):
        raise DiagramError("'sweep: grid' must map names to values", location=SourceLocation(file))
    axes = []
    for name, values in grid.items():
        where = f"{file}: sweep: grid: {name}"
        if isinstance(values, list):
            if not values:
                raise DiagramError(f"axis '{name}' has no values", location=SourceLocation(where))
            axes.append(Axis(str(name), tuple(values)))
        else:
            axes.append(Axis(str(name), parse_values(str(values), where)))
    return axes


def product(axes: list[Axis]) -> tuple[list[str], list[tuple]]:
    """Names and every configuration of the product of the axes (the last axis varies fastest)."""
    names = [a.name for a in axes]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise DiagramError(f"axis '{dup}' is given twice")
    return names, list(itertools.product(*(a.values for a in axes)))


def read_list(path: str | Path) -> tuple[list[str], list[tuple]]:
    """Configurations from a CSV file: a header of names, then one configuration per line;
    each cell is read as YAML (so ``0.01``, ``3`` and ``[5, 5, 0]`` are numbers and vectors)."""
    path = Path(path)
    try:
        with path.open(newline="") as fh:
            rows = [r for r in csv.reader(fh) if any(c.strip() for c in r)]
    except OSError as exc:
        raise DiagramError(f"cannot read the configuration list {path}: {exc}") from None
    if len(rows) < 2:
        raise DiagramError(f"{path}: needs a header line of names and at least one configuration")
    names = [n.strip() for n in rows[0]]
    configs = []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(names):
            raise DiagramError(f"has {len(row)} values for {len(names)} names",
                               location=SourceLocation(str(path), line))
        values = []
        for cell, name in zip(row, names):
            try:
                values.append(_plain(load_located(cell, f"{path}:{line}")))
            except (DiagramError, ValueError):
                raise DiagramError(f"cannot read {name} = {cell!r}",
                                   location=SourceLocation(str(path), line)) from None
        configs.append(tuple(values))
    return names, configs
