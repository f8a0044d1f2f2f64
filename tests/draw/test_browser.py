"""The SVG as a real browser renders it, against matplotlib's PNG of the same scene: two
independent renderers must put the same ink in the same places. Runs where a headless
Chromium is installed (Debian: chromium-headless-shell or chromium); skipped, saying so,
elsewhere (.ci/run installs Debian's chromium, so CI runs it)."""
from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from blocks.draw import drawing
from blocks.io import load_diagram

DIAGRAMS = Path(__file__).resolve().parents[2] / "diagrams"
BROWSERS = ("chromium-headless-shell", "chromium", "chromium-browser", "google-chrome", "chrome")
SCALE = 2          # device pixels per SVG unit, as the PNG's 144 dpi
REACH = 3          # px: ink of one rendering must lie this close to ink of the other
AGREEMENT = 0.97   # fraction of ink that does (measured 0.995; another diagram gives 0.35)


def browser() -> str:
    found = next((shutil.which(b) for b in BROWSERS if shutil.which(b)), None)
    if found is None:
        pytest.skip(f"no headless browser on PATH (looked for {', '.join(BROWSERS)}); "
                    f"`apt-get install chromium-headless-shell` to run this comparison")
    return found


def screenshot(exe: str, svg: Path, size: tuple[float, float], png: Path) -> Path:
    w, h = (math.ceil(v) for v in size)
    proc = subprocess.run([exe, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                           f"--force-device-scale-factor={SCALE}", f"--window-size={w},{h}",
                           f"--screenshot={png}", svg.as_uri()],
                          capture_output=True, text=True, timeout=120)
    assert png.is_file(), proc.stderr
    return png


def ink(png: Path) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(png).convert("L")) < 160


def near(mask: np.ndarray) -> np.ndarray:
    from PIL import Image, ImageFilter

    grown = Image.fromarray(mask.astype(np.uint8) * 255).filter(ImageFilter.MaxFilter(2 * REACH + 1))
    return np.asarray(grown) > 0


def agreement(a: np.ndarray, b: np.ndarray) -> float:
    h, w = min(a.shape[0], b.shape[0]), min(a.shape[1], b.shape[1])
    a, b = a[:h, :w], b[:h, :w]
    return min((a & near(b)).sum() / a.sum(), (b & near(a)).sum() / b.sum())


@pytest.mark.study  # the paper's figures 2 and 3
def test_browser_renders_fig2_as_matplotlib_draws_it(tmp_path):
    exe = browser()
    b, c = (drawing(load_diagram(DIAGRAMS / f"{s}.yaml")) for s in ("scheme_b", "scheme_c"))
    svg = tmp_path / "fig2.svg"
    svg.write_text(b.svg())
    shot = screenshot(exe, svg, b.size, tmp_path / "fig2_browser.png")
    drawn_b, drawn_c = b.save(tmp_path / "fig2_matplotlib.png"), c.save(tmp_path / "fig3_matplotlib.png")
    assert abs(ink(shot).shape[1] - ink(drawn_b).shape[1]) <= SCALE  # same size, to a pixel's rounding
    assert agreement(ink(shot), ink(drawn_b)) >= AGREEMENT
    # the measure tells drawings apart: Figure 3's does not pass for Figure 2's
    assert agreement(ink(shot), ink(drawn_c)) < 0.6
