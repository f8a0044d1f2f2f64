"""The solver a hybrid diagram integrates its continuous states with, checked once for Python
and files alike (``solver:`` in YAML, ``solver=`` in Python, ``--set solver.method=...``).

``rk4`` is the classical fixed-step Runge–Kutta method, ``substeps`` steps per base sample,
vectorised over the batch; the others are :func:`scipy.integrate.solve_ivp`'s methods, adaptive,
with ``rtol``, ``atol`` and ``max_step``. Batch rows are integrated together as one system, so
a row agrees with its lone run to the solver's tolerance (bit for bit with ``rk4`` unless an
event of another row shortens a step).
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields
from typing import Any, Mapping

from .errors import DiagramError

ADAPTIVE_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
METHODS = ("rk4",) + ADAPTIVE_METHODS
DEFAULT_METHOD, DEFAULT_RTOL, DEFAULT_ATOL = "RK45", 1e-8, 1e-10


@dataclass(frozen=True)
class Solver:
    """How continuous states are integrated between ticks.

    ``method``: "rk4" or a solve_ivp method (:data:`ADAPTIVE_METHODS`); ``rtol``, ``atol``
    (units of the states) and ``max_step`` (s; None: no bound but the sample interval) for the
    adaptive methods; ``substeps``: rk4 steps per base sample time T. The default, RK45 at
    rtol 1e-8 and atol 1e-10, is tight enough that results do not carry a visible solver error
    (Simulink's default 1e-3 does)."""

    method: str = DEFAULT_METHOD
    rtol: float = DEFAULT_RTOL
    atol: float = DEFAULT_ATOL
    max_step: float | None = None
    substeps: int = 1

    @property
    def adaptive(self) -> bool:
        return self.method != "rk4"

    def as_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


KEYS = tuple(f.name for f in fields(Solver))


def check_solver(value: Any, *, location=None) -> Solver:
    """A :class:`Solver` from a Solver, a method name, a mapping of its fields or None (the
    default). Refuses unknown keys and methods and non-positive tolerances with a DiagramError
    naming the key."""
    if value is None:
        return Solver()
    if isinstance(value, Solver):
        return check_solver(value.as_dict(), location=location)
    if isinstance(value, str):
        value = {"method": value}
    if not isinstance(value, Mapping):
        raise DiagramError(f"'solver' must be a method name or a mapping of {', '.join(KEYS)}, "
                           f"got {value!r}", location=location)
    unknown = [k for k in value if k not in KEYS]
    if unknown:
        raise DiagramError(f"unknown solver setting '{unknown[0]}'; known: {', '.join(KEYS)}",
                           location=location)
    method = value.get("method", DEFAULT_METHOD)
    if method not in METHODS:
        raise DiagramError(f"'solver.method' must be one of {', '.join(METHODS)}, got {method!r}",
                           location=location)
    out = {"method": method}
    for key in ("rtol", "atol"):
        if key in value:
            out[key] = _positive(value[key], f"solver.{key}", location)
    if value.get("max_step") is not None:
        out["max_step"] = _positive(value["max_step"], "solver.max_step", location)
    if "substeps" in value:
        n = value["substeps"]
        if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 1:
            raise DiagramError(f"'solver.substeps' must be a positive integer, got {n!r}",
                               location=location)
        out["substeps"] = int(n)
    return Solver(**out)


def with_setting(solver: Solver, key: str, value: Any, *, location=None) -> Solver:
    """``solver`` with one setting changed (``--set solver.rtol=1e-9``), checked."""
    if key not in KEYS:
        raise DiagramError(f"unknown solver setting '{key}'; known: {', '.join(KEYS)}",
                           location=location)
    return check_solver({**solver.as_dict(), key: value}, location=location)


def _positive(value: Any, what: str, location) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) \
            or not (math.isfinite(value) and value > 0):
        raise DiagramError(f"'{what}' must be a positive number, got {value!r}", location=location)
    return float(value)


__all__ = ["Solver", "METHODS", "ADAPTIVE_METHODS", "check_solver", "with_setting"]
