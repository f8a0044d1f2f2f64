"""The gallery's pages (docs/_ext/example_gallery.py) without building the docs: each example's
title is a whole first sentence, short, and the rest of its docstring follows as prose; every
example that takes an output folder is given one, so its figures reach its page."""
from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "_ext"))
import example_gallery  # noqa: E402

EXAMPLES = sorted(p for p in (ROOT / "examples").glob("*.py") if not p.name.startswith("_"))


@pytest.mark.parametrize("example", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_title_is_the_first_sentence(example):
    title, body = example_gallery._docstring(example)
    doc = " ".join(ast.get_docstring(ast.parse(example.read_text())).split())
    assert doc.startswith(title) and len(title) <= 100, title
    assert title.count("(") == title.count(")"), title  # not cut inside a parenthesis
    after = doc[len(title):].lstrip(".")
    assert after == "" or after.startswith(" "), title  # ends where a sentence ends
    assert " ".join(body.split()) == after.strip()  # the rest, all of it, as prose


@pytest.mark.parametrize("example", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_examples_that_take_an_output_folder_are_given_one(example):
    usage = ast.get_docstring(ast.parse(example.read_text()))
    takes_out = re.search(r"\[(\w+ )*OUT(_DIR)?\]", usage) is not None
    assert takes_out == (example.stem in example_gallery.ARGUMENTS), example.name
    page = example_gallery._page(example, "printed\n", [])
    assert page.startswith("# ") and f"examples/{example.name}" in page
    assert "It draws no figure" in page and "printed" in page
    assert "## Figures" in example_gallery._page(example, "", ["a.png"])


def test_every_example_given_arguments_exists():
    assert set(example_gallery.ARGUMENTS) <= {p.stem for p in EXAMPLES}
