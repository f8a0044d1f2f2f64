"""`blocks reproduce`: the study's command, added to `blocks` through the ``blocks.commands``
entry point (``pyproject.toml``).

Imported whenever `blocks` builds its parser, so the experiments are imported only when the
command runs.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from blocks.cli import EXIT_OK, engine_option

from .experiments.paper import ENGINE as PAPER_ENGINE  # its runs and eta sweeps; see there


def add_reproduce(subparsers) -> None:
    """Add ``blocks reproduce`` to the `blocks` command's subparsers (argparse's)."""
    rp = subparsers.add_parser("reproduce", help="reproduce the paper's Tables 1-2 and Figures 1-6")
    rp.add_argument("--out", default="results/reproduce", help="output folder")
    rp.add_argument("--diagrams", help="folder of the paper's diagrams (default: ./diagrams)")
    rp.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None)
    engine_option(rp, PAPER_ENGINE)
    rp.set_defaults(handler=run_reproduce)


def run_reproduce(args) -> int:
    """Write the paper's tables, figures and metrics to ``args.out``; exit code 0."""
    from .experiments.reproduce import reproduce

    reproduce(Path(args.out), progress=args.progress, diagrams=args.diagrams, engine=args.engine)
    return EXIT_OK
