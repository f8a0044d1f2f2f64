"""The kinds of FMU `blocks export-fmu KIND` builds: the toolkit's own and those plugins register.

The toolkit's kind is ``lti`` (:mod:`blocks.fmu.cli`); a plugin adds its own by calling
:func:`register_export_kind` when it is imported (the Jung & Hsia study registers ``plant``),
so this module never imports a plugin: :func:`export_kinds` loads the installed ones through
:mod:`blocks.catalog`, as for their block types.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import Callable


@dataclass(frozen=True)
class ExportKind:
    """One KIND of ``blocks export-fmu KIND``.

    ``add_options(parser)`` adds the kind's own options to its argparse parser (every kind also
    gets ``--fmi {2,3}`` and ``-o/--out``, required where ``out_required``); ``export(args)``
    builds the FMU the parsed options ask for and returns the path it wrote, raising
    DiagramError for a bad value (exit code 2) and FMUBuildError for a failed build (exit 1).
    ``builds``: (file name, command) for the files it writes by default, so that an FMU block
    naming a missing one can say how to build it.
    """

    name: str
    help: str
    add_options: Callable[[argparse.ArgumentParser], None]
    export: Callable[[argparse.Namespace], Path]
    out_required: bool = False
    builds: tuple[tuple[str, str], ...] = ()

    @property
    def plugin(self) -> str | None:
        """The plugin that registered this kind (by the module of its export function), or None
        for the toolkit's own."""
        from ..catalog import plugin_of

        return plugin_of(self.export.__module__)


_KINDS: dict[str, ExportKind] = {}


def register_export_kind(kind: ExportKind) -> ExportKind:
    """Make ``kind`` available as ``blocks export-fmu <kind.name>``; a second, different kind of
    the same name is refused (ValueError), as a block type registered twice is."""
    if kind.name in _KINDS and _KINDS[kind.name] != kind:
        raise ValueError(f"FMU export kind '{kind.name}' is registered twice")
    _KINDS[kind.name] = kind
    return kind


def export_kinds() -> dict[str, ExportKind]:
    """Every kind known, by name: the toolkit's and those of the installed plugins that loaded."""
    from .. import catalog
    from . import cli  # noqa: F401  (registers the toolkit's own kind, lti)

    catalog.registry()
    return dict(sorted(_KINDS.items()))


def build_command(file_name: str) -> str | None:
    """The command that builds an FMU of this file name by default, if a kind says so."""
    for kind in export_kinds().values():
        for name, command in kind.builds:
            if name == file_name:
                return command
    return None
