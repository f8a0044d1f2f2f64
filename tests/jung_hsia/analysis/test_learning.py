"""Learning-loop model (eq. 15-18) and the measured η edge."""
from pathlib import Path

import numpy as np
import pytest

import blocks
from blocks.jung_hsia.analysis import learning
from blocks.jung_hsia.analysis.eta_search import measured_edge, run_candidates

DIAGRAMS = Path(__file__).resolve().parents[3] / "diagrams"


def paper_setup(rho=1.2):
    return learning.LearningSetup(np.full(3, 100.0), np.full(3, 20.0), 0.005, 0.9, rho)


def test_loop_gains_of_the_two_forms():
    for form, gain in (("residual", 3.0), ("literal", 100.0**2 + 20.0**2 + 1)):
        d, r = learning.directions(100.0, 20.0, form)
        assert np.array([100.0, 20.0, 1.0]) @ d == pytest.approx(gain)
    # J = U·V (eq. 17) and the two forms' outer products are J and Jᵀ
    from blocks.jung_hsia.nn.gradients import plant_jacobian

    J = plant_jacobian(np.array([100.0]), np.array([20.0]), 3)
    d, r = learning.directions(100.0, 20.0, "residual")
    np.testing.assert_allclose(np.outer(d, r), J)
    d, r = learning.directions(100.0, 20.0, "literal")
    np.testing.assert_allclose(np.outer(d, r), J.T)
    # rank n, as the README says: for the 3 joints of the arm, J (9 × 9) has rank 3
    J3 = plant_jacobian(np.full(3, 100.0), np.full(3, 20.0), 9)
    assert J3.shape == (9, 9) and np.linalg.matrix_rank(J3) == 3


def test_predicted_edge_is_where_the_radius_crosses_one():
    s = paper_setup()
    for form in learning.FORMS:
        edge = learning.predicted_edge(s, form)
        assert learning.spectral_radius(s, 0.99 * edge, form) < 1.0
        assert learning.spectral_radius(s, 1.01 * edge, form) > 1.0
    # the paper's η: residual stable, literal explosive
    assert learning.spectral_radius(s, 0.06, "residual") < 1.0
    assert learning.spectral_radius(s, 0.06, "literal") > 100.0
    ratio = learning.predicted_edge(s, "residual") / learning.predicted_edge(s, "literal")
    assert 1000 < ratio < 10401 / 3 * 1.5


def test_edge_scales_inversely_with_hidden_magnitude():
    a = learning.predicted_edge(paper_setup(1.0), "residual")
    b = learning.predicted_edge(paper_setup(2.0), "residual")
    assert a / b == pytest.approx(2.0, rel=1e-6)


def test_hidden_magnitude_of_the_paper_network():
    d = blocks.load_diagram(DIAGRAMS / "scheme_b.yaml")
    rho = learning.hidden_magnitude(d, "nn", "traj", seed=0)
    assert 1.0 < rho["min"] <= rho["mean"] <= rho["max"] < 1.0 + 6   # tanh: each h² < 1


def test_candidates_rows_are_independent_and_reproducible():
    d = blocks.load_diagram(DIAGRAMS / "scheme_b.yaml")
    etas = [0.06, 0.5, 2.0]
    a = run_candidates(d, "nn", etas, "residual", steps=120)
    b = run_candidates(d, "nn", etas, "residual", steps=120)
    assert a == b
    assert a[0].stable and not a[1].stable and not a[2].stable
    # a row's verdict does not depend on the rows beside it
    alone = run_candidates(d, "nn", [0.5], "residual", steps=120)
    assert alone[0].diverged_at == a[1].diverged_at


def test_bisection_brackets_the_edge_and_is_reproducible_from_the_seed():
    d = blocks.load_diagram(DIAGRAMS / "scheme_b.yaml")
    kw = dict(seed=0, rows=3, refine_rows=3, rounds=1, steps=100)
    a = measured_edge(d, "nn", "literal", 3e-4, **kw)
    b = measured_edge(d, "nn", "literal", 3e-4, **kw)
    assert a.edge == b.edge and a.candidates == b.candidates
    lo, hi = a.bracket
    assert lo < a.edge < hi
    stable = {c.eta: c.stable for c in a.candidates}
    assert stable[lo] and not stable[hi]      # a converging η below a diverging one
    assert a.bisection_steps >= 2


def test_the_readme_numbers_of_the_scheme_b_model():
    d = blocks.load_diagram(DIAGRAMS / "scheme_b.yaml")
    setup, nn, traj = learning.setup_from(d)
    assert setup.rho == pytest.approx(1.228, abs=5e-4)
    assert learning.spectral_radius(setup, 0.06, "literal") == pytest.approx(765, rel=2e-3)
    assert learning.spectral_radius(setup, 0.06, "residual") == pytest.approx(0.953, abs=5e-4)
    assert learning.predicted_edge(setup, "residual") == pytest.approx(0.93, abs=5e-3)
    assert learning.predicted_edge(setup, "literal") == pytest.approx(2.8e-4, abs=5e-6)


def test_scheme_c_model_differences_phi_d():
    s = learning.LearningSetup(np.full(3, 100.0), np.full(3, 20.0), 0.005, 0.9, 1.2, phi="pd")
    d, r = learning.directions(100.0, 20.0, "residual", "pd")
    assert d.shape == r.shape == (2,)
    m = learning.joint_model(100.0, 20.0, 0.005, 0.05, 0.9, 1.2, "residual", "pd")
    # Scheme C reads no ε̈: the measured-ε̈ state feeds nothing back
    assert np.all(m.A[:, 2] == 0.0)
    for form in learning.FORMS:
        edge = learning.predicted_edge(s, form)
        assert learning.spectral_radius(s, 0.99 * edge, form) < 1.0 < learning.spectral_radius(s, 1.01 * edge, form)
