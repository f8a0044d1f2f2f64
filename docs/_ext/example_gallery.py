"""The gallery: every script in ``examples/`` run as a user runs it, one page each with its
docstring as prose, what it prints, the figures it wrote and its source.

Each example runs in a fresh folder (with ``diagrams/`` and ``examples/`` linked in, since
examples open the repository's diagrams by relative path) with ``MPLBACKEND=Agg``; an example
that writes into an output folder it is given is given ``out/`` there (:data:`ARGUMENTS`), and
the images it leaves in its folder are its figures. A failing example fails the build, with
its output. The page's title is the docstring's first sentence (PEP 257's summary line).
"""
from __future__ import annotations

import ast
import os
import re
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from sphinx.errors import ExtensionError

IMAGES = (".png", ".svg")
TIMEOUT_S = 600
#: the command-line arguments of the examples that take an output folder (``{out}``), as their
#: usage lines give them; the others take none
ARGUMENTS = {
    "closed_loop_python": ["{out}"],
    "dc_motor_pi": ["{out}"],
    "error_dynamics_gains": ["20", "0.7", "{out}"],
}
_SENTENCE_END = re.compile(r"(?<=[.?!])\s+(?=[A-Z`(])")


def _docstring(path: Path) -> tuple[str, str]:
    """(title, the rest as Markdown): the title is the first sentence of the docstring's first
    paragraph, whatever its line breaks; the rest is what follows it."""
    doc = ast.get_docstring(ast.parse(path.read_text())) or path.stem
    first, _, later = doc.partition("\n\n")
    first = " ".join(first.split())
    title = _SENTENCE_END.split(first, maxsplit=1)[0]
    rest = first[len(title):].strip()
    body = "\n\n".join(part for part in (rest, later.lstrip("\n").rstrip()) if part)
    return title.rstrip("."), body


def _arguments(example: Path, out: str) -> list[str]:
    return [a.format(out=out) for a in ARGUMENTS.get(example.stem, [])]


def _run(example: Path, root: Path, src: Path) -> tuple[str, list[Path], Path]:
    work = Path(tempfile.mkdtemp(prefix=f"gallery-{example.stem}-"))
    for linked in ("diagrams", "examples"):
        (work / linked).symlink_to(root / linked, target_is_directory=True)
    env = dict(os.environ, MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join(filter(None, [str(src), os.environ.get("PYTHONPATH")])))
    done = subprocess.run([sys.executable, str(example), *_arguments(example, "out")], cwd=work,
                          env=env, capture_output=True, text=True, timeout=TIMEOUT_S)
    if done.returncode != 0:
        raise ExtensionError(f"examples/{example.name} failed (exit {done.returncode}):\n"
                             f"{done.stdout}\n{done.stderr}")
    images = sorted(p for p in work.rglob("*") if p.suffix in IMAGES and not p.is_symlink()
                    and p.relative_to(work).parts[0] not in ("diagrams", "examples"))
    return done.stdout, images, work


def _page(example: Path, output: str, images: list[str]) -> str:
    """The example's page in MyST Markdown."""
    title, body = _docstring(example)
    command = " ".join(["python", f"examples/{example.name}", *_arguments(example, "OUT")])
    lines = [f"# {title}", "", body, "", "Run it from the repository root:", "",
             "```bash", command, "```", ""]
    if output.strip():
        lines += ["## What it prints", "", "````text", *output.rstrip().splitlines(), "````", ""]
    if images:
        lines += ["## Figures", ""]
        for image in images:
            lines += [f"```{{image}} {image}", ":width: 80%", f":alt: {image}", "```", ""]
    else:
        lines += ["It draws no figure: what it prints is its result.", ""]
    lines += ["## Source", "", f"```{{literalinclude}} ../../examples/{example.name}",
              ":language: python", "```", ""]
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
        (out / f"{example.stem}.md").write_text(_page(example, output, names))
        entries.append(example.stem)
    index = ["Gallery", "=======", "",
             "The scripts in ``examples/``, run when these pages are built: each page says what",
             "the script does, shows what it prints and the figures it writes, and its source.", "", ".. toctree::", "   :maxdepth: 1", ""]
    (out / "index.rst").write_text("\n".join(index + [f"   {e}" for e in entries]) + "\n")


def setup(app):
    app.connect("builder-inited", generate)
    return {"parallel_read_safe": True, "version": "1"}
