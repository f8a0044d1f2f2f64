"""docs/images/fig2.svg, the picture of Figure 2 the README shows, is what `blocks draw
diagrams/scheme_b.yaml` draws today (the drawing is deterministic: tests/draw/test_draw.py)."""
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.study
def test_the_readmes_figure_2_is_the_drawing_of_scheme_b(tmp_path):
    from blocks.cli import main

    assert main(["draw", str(ROOT / "diagrams" / "scheme_b.yaml"), "-o", str(tmp_path / "fig2.svg")]) == 0
    assert (tmp_path / "fig2.svg").read_bytes() == (ROOT / "docs" / "images" / "fig2.svg").read_bytes(), \
        "redraw it: blocks draw diagrams/scheme_b.yaml -o docs/images/fig2.svg"
    assert "docs/images/fig2.svg" in (ROOT / "README.md").read_text()
