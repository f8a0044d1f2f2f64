"""Figures 1-6 of the Jung & Hsia reproduction, made at every build as `blocks reproduce` makes
them, into ``docs/reproduction/generated/`` (not committed: docs/.gitignore).

Figures 1-3 are ``blocks draw`` of ``diagrams/scheme_a/b/c.yaml``; Figures 4-6 plot the three
runs they need (Schemes A and B on the circle, B on the composite path) with the reproduction's
own figure functions, so the pages show what the code gives today. The runs take well under a
second each on the compiled engine (its C is built once per machine and cached), which is why
they run here rather than being committed as images.
"""
from __future__ import annotations

import shutil
import time
from pathlib import Path

from sphinx.util import logging

LOG = logging.getLogger(__name__)
#: the runs Figures 4-6 plot, by their names in `blocks reproduce`'s plan
RUNS = ("circle/A", "circle/B", "composite/B")


def generate(app) -> None:
    from blocks.jung_hsia.experiments import figures
    from blocks.jung_hsia.experiments.reproduce import plan
    from blocks.jung_hsia.experiments.runs import execute

    diagrams = Path(app.srcdir).parent / "diagrams"
    out = Path(app.srcdir) / "reproduction" / "generated"
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    start = time.perf_counter()
    figures.block_diagrams(diagrams, out)
    runs = {run.name: run for run in plan(diagrams) if run.name in RUNS}
    results = {name: execute(runs[name], None).results for name in RUNS}
    circle = {s: results[f"circle/{s}"] for s in ("A", "B")}
    figures.fig4_circle(circle, out / "fig4.png")
    figures.fig5_joint_errors(circle, out / "fig5.png")
    figures.fig6_composite(results["composite/B"], out / "fig6.png")
    LOG.info(f"reproduction figures 1-6 in {time.perf_counter() - start:.1f} s")


def setup(app):
    app.connect("builder-inited", generate)
    return {"parallel_read_safe": True, "version": "1"}
