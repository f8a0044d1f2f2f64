"""The README's first diagram, run as a visitor runs it: its YAML written to a file, its four
commands, and its Python lines; the numbers against the closed loop worked out by hand."""
from __future__ import annotations

import json
import os
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

from blocks import Results

ROOT = Path(__file__).resolve().parents[1]


def _blocks_of(section: str, language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", section, re.S)


def test_the_first_diagram_runs_as_the_readme_says(tmp_path, monkeypatch):
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## A first diagram"):text.index("## The paper's loop")]
    (yaml_text,), (commands,), (python,) = (_blocks_of(section, lang) for lang in ("yaml", "bash", "python"))
    (tmp_path / "p_control.yaml").write_text(yaml_text)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")])}
    for line in commands.strip().splitlines():
        command = re.sub(r"\s+#.*$", "", line).split()
        assert command[0] == "blocks"
        proc = subprocess.run([sys.executable, "-m", "blocks", *command[1:]], cwd=tmp_path, env=env,
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, (line, proc.stderr)
    # the loop by hand: ZOH of 1/(s+1) at T is x+ = a x + (1 - a) u, u = K (1 - x)
    a, K = math.exp(-0.01), 4.0
    x, trace = 0.0, []
    for _ in range(300):
        trace.append(x)
        x = a * x + (1 - a) * K * (1 - x)
    saved = Results.load(tmp_path / "results" / "p_control" / "results.npz")
    np.testing.assert_allclose(saved["plant.y"][:, 0, 0], trace, rtol=0, atol=1e-12)
    assert (tmp_path / "results" / "p_control" / "plot.png").stat().st_size > 1000
    assert "<svg" in (tmp_path / "p_control.svg").read_text()
    analysis = json.loads((tmp_path / "results" / "p_control" / "analysis" / "analysis.json").read_text())
    # the closed loop's one pole: a − K(1 − a)
    # (python-control's forward differences, step 1e-6, on a linear map: exact to round-off)
    assert abs(analysis["linearised"]["spectral_radius"] - abs(a - K * (1 - a))) < 1e-9
    monkeypatch.chdir(tmp_path)
    scope: dict = {}
    exec(compile(python, "README.md", "exec"), scope)
    np.testing.assert_allclose(scope["res"]["plant.y"][:, 0, 0], trace, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.abs(np.linalg.eigvals(scope["closed"].A)).max(), abs(a - K * (1 - a)),
                               rtol=1e-12)
