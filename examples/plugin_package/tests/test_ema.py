"""The example plugin's block against scipy's lfilter (an independent implementation of the
same difference equation), in a diagram built from Python and from the example YAML file."""
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import lfilter

import blocks_ema  # noqa: F401  (registers ExponentialAverage)
from blocks import load_diagram, simulate
from blocks.core import DiagramBuilder
from blocks.library import Sine

HERE = Path(__file__).resolve().parents[1]


def reference(u: np.ndarray, alpha: float) -> np.ndarray:
    """y[k] = (1 − alpha)·y[k−1] + alpha·u[k−1], y[0] = 0."""
    return lfilter([0.0, alpha], [1.0, -(1.0 - alpha)], u, axis=0)


@pytest.mark.parametrize("alpha", [0.05, 0.5, 1.0])
def test_the_average_is_the_first_order_filter(alpha):
    b = DiagramBuilder(0.01, name="ema", duration=1.0)
    b.add("wave", Sine(amplitude=[1.0, 2.0], frequency=3.0))
    b.add("ema", blocks_ema.ExponentialAverage(alpha=alpha))
    b.connect("wave.y", "ema.u")
    b.record("wave.y", "ema.y")
    res = simulate(b.build())
    u = res["wave.y"][:, 0]
    np.testing.assert_allclose(res["ema.y"][:, 0], reference(u, alpha), rtol=1e-12, atol=1e-14)


def test_one_alpha_per_batch_row_is_each_rows_lone_run():
    b = DiagramBuilder(0.01, name="ema", duration=0.5, batch=2)
    b.add("wave", Sine(amplitude=1.0, frequency=2.0))
    b.add("ema", blocks_ema.ExponentialAverage(alpha={"per_row": [0.1, 0.7]}))
    b.connect("wave.y", "ema.u")
    res = simulate(b.build())
    u = res["wave.y"][:, 0]
    for row, alpha in enumerate((0.1, 0.7)):
        np.testing.assert_allclose(res["ema.y"][:, row], reference(u, alpha), rtol=1e-12, atol=1e-14)


def test_the_example_diagram_runs_with_its_shared_alpha():
    d = load_diagram(HERE / "smoothing.yaml", ["alpha=0.2"])
    res = simulate(d)
    np.testing.assert_allclose(res["smooth.y"][:, 0], reference(res["wave.y"][:, 0], 0.2),
                               rtol=1e-12, atol=1e-14)
