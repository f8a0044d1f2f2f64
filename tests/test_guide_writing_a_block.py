"""docs/guide/writing_a_block.md's code, run as the page shows it: its two block classes, its
diagram, its run and its error, each printing what the page says; the run against the lags'
analytic step responses."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from blocks.core import REGISTRY, DiagramError

PAGE = Path(__file__).resolve().parents[1] / "docs" / "guide" / "writing_a_block.md"


def _fenced(text: str, language: str) -> list[str]:
    return re.findall(rf"^```{language}\n(.*?)^```$", text, re.S | re.M)


@pytest.fixture
def page(tmp_path, monkeypatch):
    """The page's code blocks, its diagram written to lags.yaml in a fresh folder, and a
    registry that forgets the page's types afterwards (other tests list every type)."""
    text = PAGE.read_text()
    python, (yaml_text,), printed = _fenced(text, "python"), _fenced(text, "yaml"), _fenced(text, "text")
    (tmp_path / "lags.yaml").write_text(yaml_text)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(REGISTRY, "types", dict(REGISTRY.types))
    return python, yaml_text, printed


def _run(code: str, scope: dict, capsys) -> str:
    exec(compile(code, str(PAGE), "exec"), scope)
    return capsys.readouterr().out


def test_the_pages_blocks_run_as_it_says(page, capsys):
    (define, run, refuse), _, printed = page
    scope: dict = {}
    assert _run(define, scope, capsys) == ""
    assert {"DiscreteLag", "ContinuousLag"} <= set(REGISTRY.types)
    assert _run(run, scope, capsys) == printed[0]
    res = scope["res"]
    k = np.arange(100)
    for row, tau in enumerate((0.1, 0.2)):  # the exact discretisation of a step: 1 − a^k
        np.testing.assert_allclose(res.row("lag.y", row)[:, 0], 1 - np.exp(-k * 0.01 / tau), atol=1e-14)
    # every: 5, dt = 0.05 s: the update at tick 5j, held for five ticks
    np.testing.assert_allclose(res.row("slow_lag.y")[:, 0], 1 - np.exp(-(k // 5) * 0.05 / 0.1), atol=1e-14)
    # the continuous lag under a step: 1 − exp(−t/tau), to the solver's tolerance
    np.testing.assert_allclose(res.row("plant.y")[:, 0], 1 - np.exp(-k * 0.01 / 0.1), atol=1e-8)
    assert _run(refuse, scope, capsys) == printed[1]


def test_the_pages_located_error(page, capsys):
    (define, _, _), yaml_text, printed = page
    scope: dict = {}
    _run(define, scope, capsys)
    lines = yaml_text.splitlines()
    plant = next(i for i, line in enumerate(lines) if line.strip() == "plant:")
    params = next(i for i in range(plant, len(lines)) if "params: {tau: 0.1}" in lines[i])
    lines[params] = lines[params].replace("tau: 0.1", "tau: -1")
    Path("lags.yaml").write_text("\n".join(lines) + "\n")
    with pytest.raises(DiagramError) as error:
        scope["blocks"].load_diagram("lags.yaml")
    assert str(error.value) + "\n" == printed[2]


def test_the_guide_links_the_page():
    docs = PAGE.parents[1]
    assert "writing_a_block" in (docs / "guide" / "index.md").read_text()
    assert "writing_a_block" in (docs / "guide" / "plugins.md").read_text()
