"""Every block type a diagram file may name: the toolkit's own and those of installed plugins.

Diagram files may only name types found here (or registered by the user's own Python code):
YAML never imports modules. Which plugins run is the user's choice of environment: a package
contributes block types through the ``blocks.blocks`` entry-point group (as pytest plugins
do), and installing it is what enables it. The Jung & Hsia study ships this way
(:mod:`blocks.jung_hsia`, named in ``pyproject.toml``), so the toolkit never imports it.

A module that is importable but declares no entry point is loaded by name only where the user
says so: ``blocks --plugin MODULE`` (which passes it on to the processes a run starts through
the ``BLOCKS_PLUGINS`` environment variable, module names separated by commas) or a diagram's
``plugins:`` list, which names installed modules, never files (:func:`load_module`).
"""
from __future__ import annotations

import functools
import importlib
import importlib.machinery
import os
import re
import sys
from importlib import metadata
from pathlib import Path

from .core.registry import REGISTRY, Registry

#: the toolkit's packages whose import registers block types; order is irrelevant
BLOCK_PACKAGES = ("blocks.library", "blocks.fmu.block")

#: the entry-point group through which installed packages contribute block types
PLUGIN_GROUP = "blocks.blocks"

_loaded: dict[str, str] = {}   # plugin name -> module it loaded
_failed: dict[str, str] = {}   # plugin name -> one line: why it did not load
_modules: dict[str, str] = {}  # module loaded by name (--plugin, plugins:) -> how it was named

#: the environment variable naming plugin modules to load (what --plugin sets for child processes)
PLUGINS_VARIABLE = "BLOCKS_PLUGINS"
_MODULE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")


def plugins() -> dict[str, str]:
    """Installed plugins that loaded: name -> module."""
    registry()
    return dict(_loaded)


def plugin_failures() -> dict[str, str]:
    """Installed plugins that failed to import: name -> one line naming the module and the
    error (their block types are missing; the rest of the toolkit works)."""
    registry()
    return dict(_failed)


@functools.lru_cache(maxsize=1)
def _entry_points() -> tuple:
    """The installed plugins' entry points, read once per process: the scan of every installed
    distribution costs milliseconds, and registry() is asked for at every diagram built."""
    return tuple(metadata.entry_points(group=PLUGIN_GROUP))


def _load_plugins() -> None:
    for ep in _entry_points():
        if ep.name in _loaded or ep.name in _failed:
            continue
        try:
            importlib.import_module(_module_of(ep))
        except Exception as exc:  # a broken plugin must not break the toolkit: say which
            _failed[ep.name] = failure_line("plugin", ep, exc)
        else:
            _loaded[ep.name] = ep.value


def _module_of(ep: metadata.EntryPoint) -> str:
    return ep.value.split(":")[0].strip()


def failure_line(what: str, ep: metadata.EntryPoint, exc: BaseException, failed_to: str = "import") -> str:
    """One line saying which plugin (``what`` and the entry point's name and value) failed and
    why: the exception's type and message, its whitespace folded so that it stays one line."""
    message = " ".join(str(exc).split())
    return f"{what} '{ep.name}' ({ep.value}) failed to {failed_to}: {type(exc).__name__}: {message}"


def load_module(module: str, origin: str, *, installed_only: bool = False,
                location=None) -> None:
    """Import plugin ``module`` (a dotted module name, never a path), whose import registers
    block types; ``origin`` says who named it ("--plugin", "the diagram's plugins:"). A module
    that is not found or fails to import is a one-line DiagramError naming it.

    ``installed_only`` (a diagram's list): the module must be found on the Python path without
    the working directory, so a diagram can make Python import only what is installed in the
    environment the user chose, never a file that came with the diagram."""
    from .core.errors import DiagramError

    if not isinstance(module, str) or not _MODULE.match(module):
        raise DiagramError(f"a plugin is a module name (my_blocks, pkg.blocks), never a path; got "
                           f"{module!r} ({origin})", location=location)
    if module in _modules:
        return
    if installed_only and module.split(".")[0] not in sys.modules:
        here = Path.cwd().resolve()
        path = [p for p in sys.path if p and Path(p).resolve() != here]
        if importlib.machinery.PathFinder.find_spec(module.split(".")[0], path) is None:
            raise DiagramError(f"plugin '{module}' ({origin}) is not installed: no module of that "
                               f"name on the Python path (a diagram names installed modules; "
                               f"install the package, or name it with blocks --plugin)",
                               location=location)
    try:
        importlib.import_module(module)
    except Exception as exc:  # a broken plugin is one line naming it, never a traceback
        message = " ".join(str(exc).split())
        raise DiagramError(f"plugin '{module}' ({origin}) failed to import: "
                           f"{type(exc).__name__}: {message}", location=location) from None
    _modules[module] = origin


def _load_environment_plugins() -> None:
    from .core.errors import DiagramError

    for module in filter(None, (m.strip() for m in os.environ.get(PLUGINS_VARIABLE, "").split(","))):
        if module in _modules or module in _failed:
            continue
        try:
            load_module(module, f"from {PLUGINS_VARIABLE}")
        except DiagramError as exc:
            _failed[module] = str(exc)


def plugin_of(module: str) -> str | None:
    """The name of the loaded plugin whose package holds ``module`` (a dotted module name, as a
    block class's ``__module__``), or None for the toolkit's own and the user's own code."""
    registry()
    for name, value in _loaded.items():
        package = value.split(":")[0].strip()
        if module == package or module.startswith(package + "."):
            return name
    for package in _modules:
        if module == package or module.startswith(package + "."):
            return package
    return None


def registry() -> Registry:
    """The registry with the toolkit's block types and every installed plugin's loaded."""
    for name in BLOCK_PACKAGES:
        importlib.import_module(name)
    _load_plugins()
    _load_environment_plugins()
    return REGISTRY


def unknown_type_hint() -> str:
    """What to add to an 'unknown block type' message: the plugins that failed to load."""
    return "".join(f" ({line})" for line in plugin_failures().values())
