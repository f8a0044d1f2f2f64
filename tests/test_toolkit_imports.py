"""The toolkit never imports the Jung & Hsia study, and core and the block library never
import an engine: the study and the engines plug in (issue 15).

Every import statement of every module of ``src/blocks`` outside ``src/blocks/jung_hsia/``
(at module level or inside a function), and every ``importlib.import_module`` of a literal
name, is resolved to an absolute module name and checked.
"""
from __future__ import annotations

import ast
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "blocks"
STUDY = "blocks.jung_hsia"
ENGINE = "blocks.codegen"


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_names(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module name) of everything ``path`` imports."""
    here = module_name(path)
    package = here if path.name == "__init__.py" else here.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[:len(package.split(".")) - (node.level - 1)]
                base = ".".join(anchor + ([node.module] if node.module else []))
            # `from blocks import jung_hsia` imports the study as much as `import blocks.jung_hsia`
            found += [(node.lineno, f"{base}.{alias.name}") for alias in node.names]
        elif (isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", None))
              == "import_module" and node.args and isinstance(node.args[0], ast.Constant)
              and isinstance(node.args[0].value, str)):
            found.append((node.lineno, node.args[0].value))
    return found


def imports_the_study(name: str) -> bool:
    return name == STUDY or name.startswith(STUDY + ".")


def offenders(of=imports_the_study, rooms: tuple[str, ...] | None = None) -> dict[str, list[str]]:
    """Modules (of ``rooms``, default every toolkit module) importing a name ``of`` accepts."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel.startswith("jung_hsia/") or (rooms is not None and not rel.startswith(rooms)):
            continue
        bad = [f"line {line}: {name}" for line, name in sorted(imported_names(path)) if of(name)]
        if bad:
            out[rel] = bad
    return out


def test_no_toolkit_module_imports_the_study():
    found = offenders()
    assert not found, "the toolkit imports blocks.jung_hsia (let the study register instead):\n" + "\n".join(
        f"  src/blocks/{rel}: {', '.join(lines)}" for rel, lines in found.items())


def test_core_and_the_library_import_no_engine():
    """Engines register with core (blocks.core.engines); core and the blocks never ask for one."""
    found = offenders(lambda name: name == ENGINE or name.startswith(ENGINE + "."), ("core/", "library/"))
    assert not found, "core or the library imports blocks.codegen:\n" + "\n".join(
        f"  src/blocks/{rel}: {', '.join(lines)}" for rel, lines in found.items())
    assert offenders(lambda name: name.startswith("blocks.core"), ("library/",))  # the scan sees imports


def test_the_scan_sees_every_form_of_import(tmp_path, monkeypatch):
    """The checker itself, on a fake toolkit: each form is caught, look-alikes are not."""
    fake = tmp_path / "blocks"
    (fake / "sub").mkdir(parents=True)
    (fake / "sub" / "__init__.py").write_text("from ..jung_hsia import arm\n")
    (fake / "sub" / "a.py").write_text(
        "import blocks.jung_hsia.robot\n"
        "from blocks import jung_hsia\n"
        "def f():\n"
        "    from .. import jung_hsia as j\n"
        "    from ..jung_hsia.experiments.paper import ENGINE\n"
        "    import importlib\n"
        "    importlib.import_module('blocks.jung_hsia.plant_fmu')\n")
    (fake / "sub" / "b.py").write_text("from ..core import block\nimport jung_hsia_like\n"
                                       "from .jung_hsia_notes import x\n")
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", fake)
    found = offenders()
    assert found == {
        "sub/__init__.py": ["line 1: blocks.jung_hsia.arm"],
        "sub/a.py": ["line 1: blocks.jung_hsia.robot", "line 2: blocks.jung_hsia", "line 4: blocks.jung_hsia",
                     "line 5: blocks.jung_hsia.experiments.paper.ENGINE", "line 7: blocks.jung_hsia.plant_fmu"],
    }
