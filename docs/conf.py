"""Sphinx configuration of the blocks documentation (built with ``python -m sphinx -W``)."""
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

import blocks  # noqa: E402  (the installed package: the reference documents what users import)

project = "blocks"
author = "the blocks developers"
release = version = blocks.__version__
copyright = "2026, the blocks developers"

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_nb",
    "sphinxarg.ext",
    "block_library",
    "example_gallery",
    "reproduction_figures",
]

# Markdown pages and notebooks through MyST; notebooks are executed at every build, so the
# tutorial's outputs are what the code gives today (a failing cell fails the build).
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3
nb_execution_mode = "force"
nb_execution_raise_on_error = True
nb_execution_timeout = 300

exclude_patterns = ["_build", "build", "**.ipynb_checkpoints"]

autosummary_generate = True
# a name is documented where it is defined, not again in every package that re-exports it
autodoc_default_options = {"members": True, "show-inheritance": True, "ignore-module-all": True}
autodoc_typehints = "none"  # the numpydoc sections and signatures say it; hints repeat them
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False

html_theme = "alabaster"
html_title = "blocks"
html_static_path: list[str] = []
nitpicky = False
