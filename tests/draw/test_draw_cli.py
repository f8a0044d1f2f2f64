"""`blocks draw` on the command line: its default file, and errors as `blocks check` gives them."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BROKEN = """name: broken
T: 0.01
blocks:
  src: {type: Constant, params: {value: [1.0]}}
  g: {type: Gain, params: {K: 2.0}}
wires:
  - src.y -> g.nope
"""


def blocks_cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "blocks", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=120)


def test_a_diagram_that_does_not_build_is_not_drawn_and_errs_as_check(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text(BROKEN)
    drawn = blocks_cli("draw", str(path), "-o", str(tmp_path / "x.svg"), cwd=tmp_path)
    checked = blocks_cli("check", str(path), cwd=tmp_path)
    assert drawn.returncode == checked.returncode == 2
    assert drawn.stderr == checked.stderr
    assert len(drawn.stderr.strip().splitlines()) == 1 and "g.nope" not in drawn.stdout
    assert "block 'g', port 'nope'" in drawn.stderr and "broken.yaml:7" in drawn.stderr
    assert not (tmp_path / "x.svg").exists()
    # and so is a --set that breaks it
    loop = str(ROOT / "tests" / "diagrams" / "first_order_loop.yaml")
    bad_set = blocks_cli("draw", loop, "--set", "y.width=0", "-o", str(tmp_path / "y.svg"), cwd=tmp_path)
    check_set = blocks_cli("check", loop, "--set", "y.width=0", cwd=tmp_path)
    assert bad_set.returncode == 2 and bad_set.stderr == check_set.stderr
    assert "block 'y', parameter 'width'" in bad_set.stderr and not (tmp_path / "y.svg").exists()


@pytest.mark.parametrize("args, text", [
    (["-o", "d.jpg"], "must end in .svg, .png or .pdf"),
    (["--depth", "-1"], "--depth: expected a non-negative integer"),
    (["--depth", "x"], "--depth: expected a non-negative integer"),
])
def test_bad_options_are_one_line_errors(tmp_path, args, text):
    proc = blocks_cli("draw", str(ROOT / "diagrams" / "example_lqr.yaml"), *args, cwd=tmp_path)
    assert proc.returncode == 2 and text in proc.stderr and "Traceback" not in proc.stderr


def test_default_file_and_formats(tmp_path):
    proc = blocks_cli("draw", str(ROOT / "diagrams" / "example_lqr.yaml"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "results" / "example_lqr" / "diagram.svg"
    assert proc.stdout.strip() == f"wrote {Path('results') / 'example_lqr' / 'diagram.svg'}"
    assert out.read_text().startswith("<?xml")
    for suffix, magic in ((".png", b"\x89PNG\r\n\x1a\n"), (".pdf", b"%PDF")):
        proc = blocks_cli("draw", str(ROOT / "diagrams" / "example_lqr.yaml"), "--depth", "0",
                          "-o", f"d{suffix}", cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        assert (tmp_path / f"d{suffix}").read_bytes().startswith(magic)
