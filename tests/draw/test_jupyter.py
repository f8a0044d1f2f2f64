"""What Jupyter shows: a Diagram's drawing, a Results' table and plot, a sweep's table; none
of them touches matplotlib's backend or pyplot's figures."""
from __future__ import annotations

import base64
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import blocks
from blocks.draw import drawing
from blocks.sweep.summary import SweepTable, as_frame

ROOT = Path(__file__).resolve().parents[2]
LQR = ROOT / "diagrams" / "example_lqr.yaml"


def test_diagram_shows_its_drawing():
    d = blocks.load_diagram(LQR)
    svg = d._repr_svg_()
    assert svg == drawing(d).svg()
    assert ET.fromstring(svg).tag.endswith("svg")


def test_results_show_a_table_of_every_signal_and_a_plot():
    from blocks.library import Constant, Integrator

    # eleven recorded signals, ramps of widths 1 to 3 (the plot has something to show)
    parts = {}
    for i in range(11):
        parts[f"rate{i}"], parts[f"s{i}"] = Constant(value=[0.5 * (i + 1)] * (1 + i % 3)), Integrator()
    d = blocks.build(0.01, parts, [f"rate{i}.y -> s{i}.u" for i in range(11)], record=[f"s{i}.y" for i in range(11)])
    res = blocks.simulate(d, 0.05)
    page = res._repr_html_()
    rows = re.findall(r"<tr><td>([^<]+)</td><td>(\d+)</td><td>(\d+)</td>", page)
    assert [r[0] for r in rows] == res.names
    assert all(int(w) == res[n].shape[2] for n, w, _ in rows)
    assert f"{len(res.t)} samples" in page
    png = base64.b64decode(re.search(r'src="data:image/png;base64,([^"]+)"', page).group(1))
    assert png.startswith(b"\x89PNG\r\n\x1a\n")
    assert "the first 6 of 11 signals" in page  # the README's "a plot of the first six"


def _table(n):
    t = np.zeros(n, dtype=[("nn.eta", np.float64), ("seed", np.int64), ("Ep", np.float64),
                           ("diverged_at", np.float64)])
    t["nn.eta"], t["seed"], t["Ep"] = np.linspace(0.01, 0.1, n), np.arange(n), np.arange(n) * 0.5
    t["diverged_at"] = np.nan
    t["diverged_at"][1] = 2.5
    return t.view(SweepTable)


def test_sweep_table_shows_as_a_table_without_pandas():
    page = _table(3)._repr_html_()
    assert "<th>nn.eta</th><th>seed</th><th>Ep</th><th>diverged_at</th>" in page
    assert "<tr><th>1</th><td>0.055</td><td>1</td><td>0.5</td><td>2.5</td></tr>" in page
    assert "<td>NaN</td>" in page and "3 rows × 4 columns" in page
    long = _table(100)._repr_html_()
    body = long.split("<tbody>")[1]
    assert body.count("<tr><th>") == SweepTable.HTML_ROWS + 1 and "<th>99</th>" in long and "<th>…</th>" in long
    assert _table(3)["Ep"]._repr_html_() is None  # a column shows as numpy shows it


def test_sweep_table_to_pandas_and_as_frame():
    """The DataFrame branch, as Jupyter shows a sweep's table where pandas is installed. pandas
    is in the `test` extra, so it is imported here unguarded: a CI without it fails, not skips."""
    import pandas as pd

    table = _table(4)
    frame = table.to_pandas()
    assert list(frame.columns) == list(table.dtype.names)
    for name in table.dtype.names:
        np.testing.assert_array_equal(frame[name].to_numpy(), np.asarray(table[name]))
    shown = as_frame(np.asarray(table))
    assert isinstance(shown, pd.DataFrame) and shown.shape == (4, len(table.dtype.names))
    assert np.isnan(shown["diverged_at"][0]) and shown["diverged_at"][1] == 2.5
    assert "<table" in shown._repr_html_()  # what the notebook shows


def test_sweep_table_without_pandas(monkeypatch):
    table = _table(4)
    monkeypatch.setitem(sys.modules, "pandas", None)  # as where pandas is not installed
    with pytest.raises(ImportError):
        table.to_pandas()
    plain = as_frame(np.asarray(table))
    assert isinstance(plain, SweepTable) and plain.dtype == table.dtype


def test_none_of_them_changes_matplotlibs_backend(tmp_path):
    code = f"""
import matplotlib, numpy as np, blocks
import matplotlib.pyplot as plt
from blocks.sweep.summary import SweepTable
d = blocks.load_diagram({str(LQR)!r})
d._repr_svg_()
blocks.simulate(d, 0.05)._repr_html_()
np.zeros(2, dtype=[("a", float)]).view(SweepTable)._repr_html_()
print(matplotlib.get_backend(), plt.get_fignums())
"""
    env = dict(os.environ, MPLBACKEND="template")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          timeout=120, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["template", "[]"]
