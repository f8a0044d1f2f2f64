"""The sections of ``blocks analyze`` beyond the linearised one-step map, registered by the
packages that know the diagrams they apply to.

Every diagram gets the toolkit's own section, the linearised one-step map (:mod:`.analyze`).
A package adds sections for the diagrams it recognises by calling :func:`register_section`
when it is imported; an installed plugin is imported through the ``blocks.blocks`` entry point
(:mod:`blocks.catalog`), so the Jung & Hsia study's sections (computed-torque error dynamics,
the sampled loop, the arm loop, the learning loop's η edge) come with the study, and the
toolkit never imports it. A section is five functions:

- ``applies(diagram) -> bool``: whether the diagram has what the section analyses (its
  structure only: cheap, no simulation);
- ``compute(diagram, context) -> dict``: the entries it adds to the analysis, usually one
  under its own name; numbers (analysis.json) plus arrays for its figures under keys that start
  with ``_`` (left out of analysis.json); ``context`` is an :class:`AnalysisContext`;
- ``report(result) -> list[str]``: its part of report.md (markdown lines), from the whole result;
- ``summary(result) -> list[str]``: its lines for the terminal;
- ``figures(result, out) -> list[Path]``: the PNG files it draws into the folder ``out``.

Sections run, report and draw in the order they were registered, each after the linearised
one, and see the entries of those before them in ``context.result`` (a section may build on
another's numbers). ``report``, ``summary`` and ``figures`` are called only when the section's
name is in the result.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, TextIO

#: keys of an analysis that are not sections' (see :func:`blocks.analysis.analyze.analyze`)
RESERVED = ("diagram", "T", "seed", "at", "linearised", "loop", "io", "row", "per_row")


@dataclass(frozen=True)
class AnalysisContext:
    """What a section's ``compute`` is given besides the diagram: the time ``at`` (s) the
    analysis is about, the seed of the diagram's run, whether to ``measure`` by simulation (a
    search over real runs; False keeps to the model), where to write progress (``log``) and the
    analysis so far (``result``: the linearised section's and earlier sections' entries; read it,
    do not change it)."""

    at: float
    seed: int
    measure: bool
    log: TextIO
    result: Mapping[str, Any]


def _no_lines(result: Mapping[str, Any]) -> list[str]:
    return []


def _no_files(result: Mapping[str, Any], out: Path) -> list[Path]:
    return []


@dataclass(frozen=True)
class Section:
    """One registered section (see the module doc); ``module`` is where it was registered."""

    name: str
    applies: Callable[[Any], bool]
    compute: Callable[[Any, AnalysisContext], dict]
    report: Callable[[Mapping[str, Any]], list[str]] = _no_lines
    summary: Callable[[Mapping[str, Any]], list[str]] = _no_lines
    figures: Callable[[Mapping[str, Any], Path], list[Path]] = _no_files
    module: str = ""


_SECTIONS: dict[str, Section] = {}


def register_section(name: str, *, applies: Callable, compute: Callable, report: Callable | None = None,
                     summary: Callable | None = None, figures: Callable | None = None) -> Section:
    """Add a section to ``blocks analyze`` (see the module doc); returns it. ``name`` is the
    key of its entry in the analysis. A name registered by another module is a ValueError (two
    packages cannot both own ``eta_limit``); registering it again from the same module replaces
    it in its place (a reloaded module)."""
    if not isinstance(name, str) or not name.isidentifier() or name.startswith("_"):
        raise ValueError(f"a section's name is an identifier not starting with '_', got {name!r}")
    if name in RESERVED:
        raise ValueError(f"'{name}' is a key of every analysis, not a section's name")
    for what, fn in (("applies", applies), ("compute", compute), ("report", report),
                     ("summary", summary), ("figures", figures)):
        if fn is not None and not callable(fn):
            raise ValueError(f"section '{name}': {what} must be callable, got {fn!r}")
    module = getattr(compute, "__module__", "") or ""
    known = _SECTIONS.get(name)
    if known is not None and known.module != module:
        raise ValueError(f"section '{name}' is registered by {known.module} already "
                         f"({module} registers it again)")
    section = Section(name, applies, compute, report or _no_lines, summary or _no_lines,
                      figures or _no_files, module)
    _SECTIONS[name] = section
    return section


def sections() -> list[Section]:
    """Every registered section, in registration order, once the installed plugins are loaded
    (:func:`blocks.catalog.registry`): a diagram built from Python has not necessarily loaded
    them."""
    from .. import catalog

    catalog.registry()
    return list(_SECTIONS.values())


def applicable(diagram) -> list[Section]:
    """The registered sections that apply to ``diagram``."""
    return [s for s in sections() if s.applies(diagram)]


def present(result: Mapping[str, Any]) -> list[Section]:
    """The registered sections whose entry is in an analysis ``result``, in order."""
    return [s for s in sections() if s.name in result]


__all__ = ["AnalysisContext", "Section", "register_section", "sections", "applicable", "present",
           "RESERVED"]
