"""Results: save/load round trip, CSV columns, plots."""
from __future__ import annotations

import csv

import numpy as np
import pytest

from blocks.core import DiagramBuilder, Results, Simulator
from blocks.library import Constant, Gain, Integrator, Sine


def make_results(batch=1, steps=25):
    b = DiagramBuilder(0.02, name="res_test")
    b.add("s", Sine(amplitude=[1.0, 2.0], frequency=[1.0, 0.5]))
    b.add("c", Constant(value=3.0))
    b.add("g", Gain(K=[[1.0, -1.0]]))
    b.add("i", Integrator())
    b.connect("s.y", "g.u")
    b.connect("g.y", "i.u")
    b.record("s.y", "g.y", "i.x", "c")
    sim = Simulator(b.build(), batch=batch, seed=list(range(batch)), meta={"note": "hello",
                                                                            "nested": {"a": [1, 2]}})
    return sim.run(steps=steps)


def test_results_shape_and_access():
    res = make_results(batch=2)
    assert len(res) == 25 and res.names == ["s.y", "g.y", "i.x", "c.y"]
    assert res["s.y"].shape == (25, 2, 2) and res.row("g.y", 1).shape == (25, 1)
    np.testing.assert_allclose(res.t, np.arange(25) * 0.02)
    assert "s.y" in res and "nope" not in res
    with pytest.raises(KeyError, match="recorded: s.y"):
        res["nope"]
    assert res.status == "complete" and "25 samples" in repr(res)
    meta = res.meta
    assert meta["T"] == 0.02 and meta["batch"] == 2 and meta["seeds"] == [0, 1]
    assert meta["steps"] == 25 and meta["diagram_name"] == "res_test"
    assert meta["versions"]["numpy"] == np.__version__


@pytest.mark.parametrize("batch", [1, 3])
def test_save_load_round_trip(tmp_path, batch):
    res = make_results(batch=batch)
    path = res.save(tmp_path / "sub" / "run.npz")
    assert path == tmp_path / "sub" / "run.npz" and path.is_file()
    assert not list(path.parent.glob("*.part*"))               # no temporary file left behind
    back = Results.load(path)
    assert back.names == res.names
    for name in res.names:
        np.testing.assert_array_equal(back[name], res[name])
        assert back[name].dtype == np.float64
    np.testing.assert_array_equal(back.t, res.t)
    assert back.meta == res.meta                               # every metadata entry kept
    assert back.meta["note"] == "hello" and back.meta["nested"] == {"a": [1, 2]}
    assert back.status == "complete"


def test_save_adds_npz_suffix_and_keeps_numpy_metadata(tmp_path):
    res = Results(np.arange(3) * 0.1, {"a.y": np.ones((3, 1, 2))},
                  {"array": np.array([1.0, 2.0]), "int": np.int64(3), "status": "diverged"})
    path = res.save(tmp_path / "plain")
    assert path.suffix == ".npz"
    back = Results.load(path)
    assert back.meta["array"] == [1.0, 2.0] and back.meta["int"] == 3
    assert back.status == "diverged"


def test_load_refuses_pickles(tmp_path):
    path = tmp_path / "evil.npz"
    np.savez(path, __t__=np.arange(2.0), __meta__=np.array("{}"),
             **{"sig:a.y": np.array([object(), object()], dtype=object)})
    with pytest.raises(ValueError):
        Results.load(path)["a.y"]


def read_csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float)


def test_csv_columns_batch1(tmp_path):
    res = make_results(batch=1)
    header, data = read_csv(res.to_csv(tmp_path / "out" / "r.csv"))
    assert header == ["t", "s.y[0]", "s.y[1]", "g.y[0]", "i.x[0]", "c.y[0]"]
    assert data.shape == (25, 6)
    np.testing.assert_allclose(data[:, 0], res.t)
    np.testing.assert_allclose(data[:, 1:3], res.row("s.y"))
    np.testing.assert_allclose(data[:, 5], 3.0)


def test_csv_columns_batch_and_selection(tmp_path):
    res = make_results(batch=2)
    header, data = read_csv(res.to_csv(tmp_path / "r.csv", signals=["s.y", "i.x"]))
    assert header == ["t", "s.y[0,0]", "s.y[0,1]", "s.y[1,0]", "s.y[1,1]", "i.x[0,0]", "i.x[1,0]"]
    np.testing.assert_allclose(data[:, 3:5], res["s.y"][:, 1, :])
    np.testing.assert_allclose(data[:, 6], res["i.x"][:, 1, 0])
    with pytest.raises(KeyError):
        res.to_csv(tmp_path / "bad.csv", signals=["nope"])


def test_plot_writes_png(tmp_path):
    res = make_results(batch=2)
    path = tmp_path / "figs" / "p.png"
    fig = res.plot(["s.y", "i.x"], path)
    assert path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(fig.axes) == 2
    assert fig.axes[0].get_ylabel() == "s.y"
    assert len(fig.axes[0].lines) == 4                     # 2 rows × 2 elements
    fig2 = res.plot(["s.y"], tmp_path / "one.png", batch=1, title="row one")
    assert len(fig2.axes[0].lines) == 2
    np.testing.assert_allclose(fig2.axes[0].lines[1].get_ydata(), res["s.y"][:, 1, 1])
    with pytest.raises(KeyError):
        res.plot(["nope"], tmp_path / "x.png")


def test_row_is_one_batch_row_and_get_is_gone():
    res = make_results(batch=2)
    np.testing.assert_array_equal(res.row("s.y", 1), res["s.y"][:, 1, :])
    np.testing.assert_array_equal(res.row("s.y"), res["s.y"][:, 0, :])
    with pytest.raises(IndexError, match="batch rows 0..1"):
        res.row("s.y", 2)
    assert not hasattr(res, "get")  # no dict-like get with another meaning


def test_plot_leaves_the_matplotlib_backend_alone(tmp_path):
    """A Jupyter user's backend (here svg, set before the call) survives Results.plot, and
    pyplot is never imported."""
    import subprocess
    import sys
    import os

    code = ("import sys, matplotlib\n"
            "from blocks.core import Results\n"
            "import numpy as np\n"
            "res = Results(np.arange(5) * 0.1, {'a.y': np.ones((5, 1, 2))})\n"
            f"fig = res.plot(['a.y'], {str(tmp_path / 'p.png')!r})\n"
            "print(matplotlib.get_backend(), 'matplotlib.pyplot' in sys.modules, type(fig).__name__)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         env={**os.environ, "MPLBACKEND": "svg"})
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["svg", "False", "Figure"]
    assert (tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_sweep_and_analysis_figures_leave_the_backend_alone(tmp_path):
    """The same for the sweep's summary plot and `blocks analyze`'s figures."""
    import os
    import subprocess
    import sys

    code = ("import sys, matplotlib\n"
            "import numpy as np\n"
            "from pathlib import Path\n"
            "from blocks.sweep.summary import plot_against\n"
            "from blocks.analysis.figures import z_plane\n"
            "t = np.array([(0.01, 1.0, np.nan), (0.1, 2.0, np.nan)],\n"
            "             dtype=[('nn.eta', float), ('Ep', float), ('diverged_at', float)])\n"
            f"out = Path({str(tmp_path)!r})\n"
            "plot_against({'B': t}, 'nn.eta', out / 's.png', metric='Ep')\n"
            "z_plane(np.array([0.5 + 0.1j, 0.9]), 'z', out / 'z.png')\n"
            "print(matplotlib.get_backend(), 'matplotlib.pyplot' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         env={**os.environ, "MPLBACKEND": "svg"})
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["svg", "False"]
    for name in ("s.png", "z.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
