"""Commands that installed plugins add to `blocks`, found through the ``blocks.commands``
entry-point group (as their block types are through ``blocks.blocks``, :mod:`blocks.catalog`).

An entry point's name is the command's and its object a function ``add(subparsers)`` that adds
the command's parser with ``subparsers.add_parser(name, ...)`` and sets its handler with
``parser.set_defaults(handler=run)``, ``run(args)`` returning the exit code; in
``pyproject.toml``::

    [project.entry-points."blocks.commands"]
    reproduce = "blocks.jung_hsia.cli:add_reproduce"

`blocks` imports these modules whenever it builds its parser (``blocks --help`` lists their
commands), so they should import the work inside the handler. A plugin that fails to import,
or whose function fails, leaves every other command working: ``blocks --help`` ends with one
line naming it and the error, and its command answers with that line (exit code 2).
"""
from __future__ import annotations

from importlib import metadata

from .catalog import failure_line

GROUP = "blocks.commands"


def add_plugin_commands(subparsers) -> list[str]:
    """Add every installed plugin's command to ``subparsers`` (argparse's subparsers action);
    returns one line per plugin command that could not be added.

    A command whose plugin failed gets a stand-in parser (or keeps the one it added before
    failing) whose ``unavailable`` default is that line; a plugin naming an existing command is
    refused and the existing command kept.
    """
    problems = []
    for ep in metadata.entry_points(group=GROUP):
        if ep.name in subparsers.choices:
            problems.append(f"plugin command '{ep.name}' ({ep.value}) is not added: "
                            f"'blocks {ep.name}' exists already")
            continue
        try:
            add = ep.load()
        except Exception as exc:  # a broken plugin must not break the other commands: say which
            problem = failure_line("plugin command", ep, exc)
        else:
            problem = _add(subparsers, ep, add)
        if problem is None:
            continue
        problems.append(problem)
        parser = subparsers.choices.get(ep.name)  # there if the plugin's function failed half-way
        if parser is None:
            parser = subparsers.add_parser(ep.name, help="unavailable: its plugin failed (see the end)",
                                           add_help=False)
        parser.set_defaults(unavailable=problem)
    return problems


def _add(subparsers, ep: metadata.EntryPoint, add) -> str | None:
    """Call the plugin's ``add``; the line saying what went wrong, or None."""
    try:
        add(subparsers)
    except Exception as exc:
        return failure_line("plugin command", ep, exc, failed_to="add its command")
    parser = subparsers.choices.get(ep.name)
    if parser is None:
        return f"plugin command '{ep.name}' ({ep.value}) added no command named '{ep.name}'"
    if not callable(parser.get_default("handler")):
        return f"plugin command '{ep.name}' ({ep.value}) set no handler (set_defaults(handler=...))"
    return None
