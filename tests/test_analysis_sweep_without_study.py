"""`blocks analyze` and `blocks sweep` are the toolkit's: no module of blocks.analysis or
blocks.sweep imports the Jung & Hsia study (blocks.jung_hsia), and both work on a generic
diagram in a process where the study cannot be imported at all."""
import ast
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
STUDY = "blocks.jung_hsia"

# a process in which `import blocks.jung_hsia` (the installed plugin too) fails
BLOCKER = f"""
import importlib.abc, sys

class NoStudy(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == {STUDY!r} or name.startswith({STUDY + '.'!r}):
            raise ModuleNotFoundError(f"{{name}} is blocked in this test", name=name)
        return None

sys.meta_path.insert(0, NoStudy())
"""


def imported_modules(path: Path) -> set[str]:
    """Every module an import statement of the file names (anywhere: also inside functions),
    relative imports resolved against the file's package."""
    package = ".".join(path.relative_to(SRC).with_suffix("").parts[:-1])
    if path.name == "__init__.py":
        package = ".".join(path.relative_to(SRC).parts[:-1])
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package.split(".")[: len(package.split(".")) - node.level + 1] if node.level else []
            module = ".".join(base + ([node.module] if node.module else []))
            names.add(module)
            names.update(f"{module}.{alias.name}" for alias in node.names)
    return names


def naming_the_study(*folders: str) -> list[str]:
    """The toolkit's modules under ``folders`` (of src/blocks) with an import of the study."""
    found = []
    for folder in folders:
        for path in sorted((SRC / "blocks" / folder).rglob("*.py")):
            if any(m == STUDY or m.startswith(STUDY + ".") for m in imported_modules(path)):
                found.append(str(path.relative_to(SRC)))
    return found


def test_the_import_scan_sees_relative_and_lazy_imports():
    """The scan finds the study's own imports of the toolkit, and the plugin's of itself."""
    names = imported_modules(SRC / "blocks" / "jung_hsia" / "analysis" / "sections.py")
    assert {"blocks.analysis.sections", "blocks.jung_hsia.analysis.arm_loop"} <= names
    assert "blocks.jung_hsia.arm" in imported_modules(SRC / "blocks" / "jung_hsia" / "analysis" / "arm_loop.py")


def test_no_module_of_blocks_analysis_imports_the_study():
    assert naming_the_study("analysis") == []


def test_every_module_of_analysis_and_sweep_imports_without_the_study():
    code = BLOCKER + """
import importlib, pkgutil
import blocks.analysis, blocks.sweep
from blocks import catalog
names = []
for package in (blocks.analysis, blocks.sweep):
    for info in pkgutil.walk_packages(package.__path__, package.__name__ + "."):
        importlib.import_module(info.name)
        names.append(info.name)
print(" ".join(names))
print(catalog.plugin_failures()["jung_hsia"])
assert not any(m.startswith("blocks.jung_hsia") for m in sys.modules)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    modules, failure = out.stdout.splitlines()
    assert {"blocks.analysis.analyze", "blocks.analysis.report", "blocks.analysis.sections",
            "blocks.sweep.metrics", "blocks.sweep.plan", "blocks.sweep.execute"} <= set(modules.split())
    assert "blocked in this test" in failure


def test_example_lqr_is_analysed_and_swept_without_the_study(tmp_path):
    code = BLOCKER + f"""
import io, json
import numpy as np
import blocks
from blocks.analysis.analyze import analyze, numbers_only
from blocks.analysis.report import write
from blocks.sweep import sweep
diagram = blocks.load_diagram({str(ROOT / 'diagrams' / 'example_lqr.yaml')!r})
result = analyze(diagram, at=1.0, log=io.StringIO())
write(result, {str(tmp_path)!r})
table = sweep({str(ROOT / 'diagrams' / 'example_lqr.yaml')!r}, grid=["seed=0:2"])
print(json.dumps({{"analysis": numbers_only(result),
                  "sweep": {{n: np.asarray(table[n], float).tolist() for n in ("E", "U")}}}}))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    alone = json.loads(out.stdout)
    # the same numbers as with the study installed (it adds no section to this diagram)
    import blocks
    from blocks.analysis.analyze import analyze, numbers_only
    from blocks.sweep import sweep

    with_study = numbers_only(analyze(blocks.load_diagram(ROOT / "diagrams" / "example_lqr.yaml"), at=1.0))
    assert alone["analysis"] == json.loads(json.dumps(with_study))
    table = sweep(ROOT / "diagrams" / "example_lqr.yaml", grid=["seed=0:2"])
    for name in ("E", "U"):
        np.testing.assert_array_equal(alone["sweep"][name], np.asarray(table[name], float))
    assert (tmp_path / "report.md").read_text().startswith("# Linear analysis of `example_lqr`")
