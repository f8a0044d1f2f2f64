"""The whole loop's period map (blocks.jung_hsia.analysis.whole_loop) against a second
computation: the product of the toolkit's one-step maps (OneStepMap), each differentiated by
central differences, along the same orbit; and its spectrum's bookkeeping."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from blocks.analysis.export import Layout, OneStepMap, is_flag, with_params
from blocks.io import load_diagram
from blocks.jung_hsia.analysis import whole_loop

DIAGRAMS = Path(__file__).resolve().parents[3] / "diagrams"


def _one_step_product(diagram, eta: float, first: int, last: int) -> np.ndarray:
    """∂x(last)/∂x(first) as the product of central-difference one-step Jacobians along the run
    (the flags, 'primed', held)."""
    d = with_params(diagram, "nn", eta=eta)
    layout = Layout.of(d)
    mask = np.array([not is_flag(s) for s in layout.states for _ in range(layout.widths[s])])
    n = int(mask.sum())
    base = OneStepMap(d, batch=1)
    x = base.initial_state()
    for k in range(first):
        _, x = base(k, x)
    both = OneStepMap(d, batch=2 * n)
    product = np.eye(n)
    columns = np.flatnonzero(mask)
    for k in range(first, last):
        h = 1e-6 * (1.0 + np.abs(x[0, columns]))
        X = np.repeat(x, 2 * n, axis=0)
        X[np.arange(n), columns] += h
        X[n + np.arange(n), columns] -= h
        _, Xn = both(k, X)
        J = ((Xn[:n] - Xn[n:])[:, columns] / (2 * h[:, None])).T
        product = J @ product
        _, x = base(k, x)
    return product


@pytest.mark.parametrize("form", ["residual"])
def test_period_map_is_the_product_of_the_one_step_jacobians(form):
    """A 'period' of 6 ticks (t = 30 … 60 ms) keeps the product short; the two differ by the
    difference schemes' truncation only."""
    diagram = load_diagram(DIAGRAMS / "scheme_b.yaml")
    (p,) = whole_loop.period_maps(diagram, "nn", [0.06], form, 6)
    reference = _one_step_product(diagram, 0.06, 6, 12)
    assert p.matrix.shape == reference.shape == (270, 270)
    assert np.max(np.abs(reference - np.eye(270))) > 0.1   # the map really moves the states
    np.testing.assert_allclose(p.matrix, reference, rtol=0, atol=2e-4 * np.max(np.abs(reference)))


def test_neutral_modes_are_left_out_and_the_dominant_state_named():
    labels = ["a[0]", "a[1]", "b[0]", "c[0]"]
    steps = np.ones(4)
    grows = whole_loop._spectrum(0.1, np.diag([1.0, 1.0 + 1e-7, 0.5, 3.0]), steps, labels)
    assert grows.radius == pytest.approx(3.0) and grows.grows
    assert grows.dominant[0] == ("c[0]", pytest.approx(1.0))
    stable = whole_loop._spectrum(0.1, np.diag([1.0, 1.05, 0.5, 0.2]), steps, labels)
    assert stable.radius == pytest.approx(0.5) and not stable.grows   # 1.05: a drift, not the edge
    only_neutral = whole_loop._spectrum(0.1, np.eye(4), steps, labels)
    assert only_neutral.radius == 1.0 and not only_neutral.grows
    assert whole_loop._spectrum(0.1, np.full((4, 4), np.nan), steps, labels).grows
