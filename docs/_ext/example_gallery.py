"""The gallery: every script in ``examples/`` run as a user runs it, one page each with its
docstring, source, printed output and the figures it wrote.

Each example runs in a fresh folder (with ``diagrams/`` and ``examples/`` linked in, since
examples open the repository's diagrams by relative path) with ``MPLBACKEND=Agg``; the images
it leaves in that folder are its figures. A failing example fails the build, with its output.
"""
from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from sphinx.errors import ExtensionError

IMAGES = (".png", ".svg")
TIMEOUT_S = 600


def _docstring(path: Path) -> tuple[str, str]:
    doc = ast.get_docstring(ast.parse(path.read_text())) or path.stem
    title, _, rest = doc.partition("\n")
    return title.strip().rstrip("."), rest.strip()


def _run(example: Path, root: Path, src: Path) -> tuple[str, list[Path], Path]:
    work = Path(tempfile.mkdtemp(prefix=f"gallery-{example.stem}-"))
    for linked in ("diagrams", "examples"):
        (work / linked).symlink_to(root / linked, target_is_directory=True)
    env = dict(os.environ, MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join(filter(None, [str(src), os.environ.get("PYTHONPATH")])))
    done = subprocess.run([sys.executable, str(example)], cwd=work, env=env, capture_output=True,
                          text=True, timeout=TIMEOUT_S)
    if done.returncode != 0:
        raise ExtensionError(f"examples/{example.name} failed (exit {done.returncode}):\n"
                             f"{done.stdout}\n{done.stderr}")
    images = sorted(p for p in work.rglob("*") if p.suffix in IMAGES and not p.is_symlink()
                    and p.relative_to(work).parts[0] not in ("diagrams", "examples"))
    return done.stdout, images, work


def _page(example: Path, output: str, images: list[str]) -> str:
    title, body = _docstring(example)
    lines = [title, "=" * len(title), "", ".. code-block:: text", ""]
    lines += ["   " + l for l in body.splitlines()] + [""] if body else []
    lines += ["Run it from the repository root::", "", f"   python examples/{example.name}", ""]
    lines += [".. literalinclude:: " + f"../../examples/{example.name}", "   :language: python", ""]
    if output.strip():
        lines += ["What it prints:", "", ".. code-block:: text", ""]
        lines += ["   " + l for l in output.rstrip().splitlines()] + [""]
    for image in images:
        lines += [f".. image:: {image}", "   :width: 80%", ""]
    return "\n".join(lines)


def generate(app) -> None:
    docs = Path(app.srcdir)
    root, src = docs.parent, docs.parent / "src"
    examples = sorted(p for p in (root / "examples").glob("*.py") if not p.name.startswith("_"))
    out = docs / "gallery"
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir()
    with ThreadPoolExecutor(max_workers=2) as pool:
        runs = list(pool.map(lambda e: _run(e, root, src), examples))
    entries = []
    for example, (output, images, work) in zip(examples, runs):
        names = []
        for image in images:
            name = f"{example.stem}-{image.name}"
            shutil.copyfile(image, out / name)
            names.append(name)
        shutil.rmtree(work, ignore_errors=True)
        (out / f"{example.stem}.rst").write_text(_page(example, output, names))
        entries.append(example.stem)
    index = ["Gallery", "=======", "",
             "The scripts in ``examples/``, run when these pages are built: each page shows what",
             "the script prints and the figures it writes.", "", ".. toctree::", "   :maxdepth: 1", ""]
    (out / "index.rst").write_text("\n".join(index + [f"   {e}" for e in entries]) + "\n")


def setup(app):
    app.connect("builder-inited", generate)
    return {"parallel_read_safe": True, "version": "1"}
