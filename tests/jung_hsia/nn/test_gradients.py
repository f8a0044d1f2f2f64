"""Tests of the plant Jacobian (eq. 17) and the two output-error forms (eq. 16 / residual)."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from blocks.jung_hsia.nn.gradients import output_error, plant_jacobian
from blocks.jung_hsia.nn.network import NetShape, backward, forward, init_weights, momentum_step
from finite_differences import central_diff

N = 3  # joints
PAPER_KP = np.full(N, 100.0)  # 1/s²
PAPER_KD = np.full(N, 20.0)   # 1/s


def _spd(rng, n, lo, hi):
    """A random symmetric positive-definite, non-diagonal gain matrix."""
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return Q @ np.diag(rng.uniform(lo, hi, n)) @ Q.T


def _gains(kind):
    rng = np.random.default_rng(42)
    if kind == "paper":
        return PAPER_KP, PAPER_KD
    if kind == "diag":
        return rng.uniform(30, 300, N), rng.uniform(5, 40, N)
    if kind == "full":
        return _spd(rng, N, 30, 300), _spd(rng, N, 5, 40)
    if kind == "nonsym":
        # Not a physical gain (those are SPD), but the algebra holds for any invertible
        # matrix, and only a non-symmetric one catches a misplaced transpose.
        return (_spd(rng, N, 30, 300) + rng.normal(scale=20.0, size=(N, N)),
                _spd(rng, N, 5, 40) + rng.normal(scale=4.0, size=(N, N)))
    raise AssertionError(kind)


def _split(E, nb):
    eps, eps_dot = E[:, :N], E[:, N:2 * N]
    return eps, eps_dot, (E[:, 2 * N:] if nb == 3 else None)


def _rel_err(a, b):
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


# --- plant Jacobian -------------------------------------------------------------------------

def test_plant_jacobian_entries_match_eq17_for_diagonal_gains():
    KP = np.array([100.0, 50.0, 4.0])
    KD = np.array([20.0, 10.0, 2.0])
    J = plant_jacobian(KP, KD, 3 * N)
    ref = np.zeros((9, 9))
    for i in range(N):
        p, v, a = i, N + i, 2 * N + i
        ref[p, p], ref[p, v], ref[p, a] = 1.0, KD[i] / KP[i], 1.0 / KP[i]
        ref[v, p], ref[v, v], ref[v, a] = KP[i] / KD[i], 1.0, 1.0 / KD[i]
        ref[a, p], ref[a, v], ref[a, a] = KP[i], KD[i], 1.0
    np.testing.assert_allclose(J, ref, rtol=1e-15)
    np.testing.assert_allclose(plant_jacobian(KP, KD, 2 * N), ref[:6, :6], rtol=1e-15)
    # matrix gains given as diag matrices are the same thing
    np.testing.assert_allclose(plant_jacobian(np.diag(KP), np.diag(KD), 9), ref, rtol=1e-15)


@pytest.mark.parametrize("kind", ["paper", "diag", "full", "nonsym"])
def test_each_jacobian_row_block_solves_eq15(kind):
    """Row block k of J is eq. 15 solved for (q, q̇, q̈)[k] with the other two held fixed."""
    KP, KD = _gains(kind)
    KPm, KDm = (np.diag(KP), np.diag(KD)) if KP.ndim == 1 else (KP, KD)
    J = plant_jacobian(KP, KD, 3 * N)
    dr = np.random.default_rng(0).normal(size=3 * N)
    dqr, dqr_d, dqr_dd = dr[:N], dr[N:2 * N], dr[2 * N:]

    def eq15(dq, dq_d, dq_dd):
        return (dqr_dd - dq_dd) + KDm @ (dqr_d - dq_d) + KPm @ (dqr - dq)

    z = np.zeros(N)
    np.testing.assert_allclose(eq15(J[:N] @ dr, z, z), 0, atol=1e-12)
    np.testing.assert_allclose(eq15(z, J[N:2 * N] @ dr, z), 0, atol=1e-12)
    np.testing.assert_allclose(eq15(z, z, J[2 * N:] @ dr), 0, atol=1e-12)


def test_jacobian_has_rank_n_only():
    """J = [K_P⁻¹; K_D⁻¹; I]·[K_P K_D I]: only n of the 3n output directions are ever trained."""
    assert np.linalg.matrix_rank(plant_jacobian(PAPER_KP, PAPER_KD, 9)) == N
    assert np.linalg.matrix_rank(plant_jacobian(PAPER_KP, PAPER_KD, 6)) == N


def test_bad_arguments_are_rejected():
    e = np.zeros((1, N))
    with pytest.raises(ValueError):
        plant_jacobian(PAPER_KP, PAPER_KD, 7)
    with pytest.raises(ValueError):
        output_error(e, e, None, PAPER_KP, PAPER_KD, "residual", 9)
    with pytest.raises(ValueError):
        output_error(e, e, e, PAPER_KP, PAPER_KD, "transpose", 9)
    with pytest.raises(ValueError):
        output_error(e, e, e, PAPER_KP, PAPER_KD[:2], "literal", 9)


# --- closed forms against the explicit matrix ---------------------------------------------

gain_vec = arrays(np.float64, N, elements=st.floats(0.5, 500.0))
err_mat = arrays(np.float64, (4, 3 * N), elements=st.floats(-10.0, 10.0))


@settings(max_examples=60, deadline=None)
@given(KP=gain_vec, KD=gain_vec, E=err_mat)
def test_closed_forms_equal_explicit_jacobian_products(KP, KD, E):
    for nb in (3, 2):
        n_out = nb * N
        J = plant_jacobian(KP, KD, n_out)
        Ez = E[:, :n_out]
        scale = np.max(np.abs(J)) * max(np.max(np.abs(Ez)), 1e-300)
        # residual closed form [K_P⁻¹; K_D⁻¹; I](ε̈ + K_D ε̇ + K_P ε) == J ℰ
        g_res = output_error(*_split(Ez, nb), KP, KD, "residual", n_out)
        np.testing.assert_allclose(g_res, Ez @ J.T, rtol=1e-12, atol=1e-13 * scale)
        # literal closed form == Jᵀ ℰ (eq. 16)
        g_lit = output_error(*_split(Ez, nb), KP, KD, "literal", n_out)
        np.testing.assert_allclose(g_lit, Ez @ J, rtol=1e-12, atol=1e-13 * scale)


def test_residual_closed_form_by_hand_for_paper_gains():
    eps = np.array([[0.01, -0.02, 0.005]])       # rad
    eps_dot = np.array([[0.1, 0.0, -0.3]])       # rad/s
    eps_ddot = np.array([[1.0, 2.0, -1.0]])      # rad/s²
    s = eps_ddot + 20.0 * eps_dot + 100.0 * eps  # rad/s²
    g = output_error(eps, eps_dot, eps_ddot, PAPER_KP, PAPER_KD, "residual", 9)
    np.testing.assert_allclose(g, np.hstack([s / 100.0, s / 20.0, s]), rtol=1e-14)
    gc = output_error(eps, eps_dot, None, PAPER_KP, PAPER_KD, "residual", 6)
    sc = 20.0 * eps_dot + 100.0 * eps
    np.testing.assert_allclose(gc, np.hstack([sc / 100.0, sc / 20.0]), rtol=1e-14)
    # Scheme C ignores an acceleration error if one is passed
    np.testing.assert_array_equal(output_error(eps, eps_dot, eps_ddot, PAPER_KP, PAPER_KD, "residual", 6), gc)


@pytest.mark.parametrize("form", ["literal", "residual"])
@pytest.mark.parametrize("nb", [3, 2])
@pytest.mark.parametrize("kind", ["full", "nonsym"])
def test_full_gain_matrices_match_explicit_jacobian_and_diag_path(form, nb, kind):
    rng = np.random.default_rng(8)
    KP, KD = _gains(kind)
    assert kind == "full" or not np.allclose(KP, KP.T)
    E = rng.normal(size=(5, nb * N))
    J = plant_jacobian(KP, KD, nb * N)
    expected = E @ (J if form == "literal" else J.T)
    g = output_error(*_split(E, nb), KP, KD, form, nb * N)
    np.testing.assert_allclose(g, expected, rtol=1e-11, atol=1e-12 * np.max(np.abs(expected)))
    # the full-matrix code path fed diagonal matrices agrees with the vector fast path
    KPv, KDv = _gains("diag")
    np.testing.assert_allclose(
        output_error(*_split(E, nb), np.diag(KPv), np.diag(KDv), form, nb * N),
        output_error(*_split(E, nb), KPv, KDv, form, nb * N), rtol=1e-12)


def test_out_array_is_filled():
    E = np.random.default_rng(1).normal(size=(2, 9))
    out = np.full((2, 9), np.nan)
    r = output_error(*_split(E, 3), PAPER_KP, PAPER_KD, "literal", 9, out=out)
    assert r is out
    np.testing.assert_array_equal(out, output_error(*_split(E, 3), PAPER_KP, PAPER_KD, "literal", 9))


# --- full chain against finite differences of E under the linear plant model ------------

def _chain(scheme, nb, gains, seed=3, batch=3):
    """Network + static linear plant p = M r + c; returns (E(), g(form), cache) helpers."""
    n_out = nb * N
    KP, KD = gains
    s = NetShape(3 * N, 6, n_out)
    rng = np.random.default_rng(seed)
    W1 = rng.normal(scale=0.5, size=(batch,) + s.w1_shape)
    W2 = rng.normal(scale=0.5, size=(batch,) + s.w2_shape)
    x = rng.normal(size=(batch, s.n_in))
    desired = rng.normal(size=(batch, n_out))  # (q_d, q̇_d[, q̈_d]) in rad, rad/s, rad/s²
    c = rng.normal(size=(batch, n_out))

    def errors(M):
        y, _ = forward(W1, W2, x)
        r = y + desired if scheme == "B" else y  # Scheme B: q_r = φ_p + q_d, ...; A: q_r = φ_p
        return desired - (r @ M.T + c)

    def E(M):
        return 0.5 * np.sum(errors(M) ** 2)

    def descent(form, M):
        y, h = forward(W1, W2, x)
        g = output_error(*_split(errors(M), nb), KP, KD, form, n_out)
        return backward(W2, x, h, g)

    return W1, W2, E, descent, plant_jacobian(KP, KD, n_out)


@pytest.mark.parametrize("scheme,nb", [("A", 3), ("B", 3), ("B", 2)])  # ("B", 2) is Scheme C
@pytest.mark.parametrize("kind", ["paper", "diag", "full", "nonsym"])
@pytest.mark.parametrize("form", ["literal", "residual"])
def test_descent_direction_is_exact_gradient_of_its_plant_model(scheme, nb, kind, form):
    """literal ↔ plant p = J r + c (eq. 16 as printed); residual ↔ p = Jᵀ r + c."""
    W1, W2, E, descent, J = _chain(scheme, nb, _gains(kind))
    M = J if form == "literal" else J.T
    d1, d2 = descent(form, M)
    fd1 = -central_diff(lambda: E(M), W1)
    fd2 = -central_diff(lambda: E(M), W2)
    assert _rel_err(d1, fd1) < 1e-7
    assert _rel_err(d2, fd2) < 1e-7


@pytest.mark.parametrize("nb", [3, 2])
def test_the_two_forms_differ_for_the_paper_gains(nb):
    W1, W2, E, descent, J = _chain("B", nb, (PAPER_KP, PAPER_KD))
    fd1 = -central_diff(lambda: E(J), W1)
    lit1, lit2 = descent("literal", J)
    res1, res2 = descent("residual", J)
    assert _rel_err(lit1, fd1) < 1e-7
    # on the eq. 15 model, the residual form is not the gradient, nor parallel to it
    assert _rel_err(res1, fd1) > 0.5
    cos = np.dot(res2.ravel(), lit2.ravel()) / np.linalg.norm(res2) / np.linalg.norm(lit2)
    assert cos < 0.99
    assert not np.allclose(J, J.T)


def test_the_two_forms_coincide_when_J_is_symmetric():
    """K_P = K_D = I makes J symmetric: the difference above is due to J's asymmetry only."""
    one = np.ones(N)
    E = np.random.default_rng(4).normal(size=(3, 9))
    np.testing.assert_allclose(output_error(*_split(E, 3), one, one, "literal", 9),
                               output_error(*_split(E, 3), one, one, "residual", 9), rtol=1e-14)


# --- on-line learning sanity checks --------------------------------------------------------

def _online(plant, form, steps, eta=0.01, alpha=0.9, seed=1):
    """Scheme B with a constant set-point q_d (q̇_d = q̈_d = 0) and a static plant."""
    s = NetShape(3 * N, 6, 3 * N)
    W1, W2 = init_weights(s, [np.random.default_rng(seed)])
    p1, p2 = np.zeros_like(W1), np.zeros_like(W2)
    q_d = np.array([[0.3, -0.2, 0.5]])  # rad
    desired = np.hstack([q_d, np.zeros_like(q_d), np.zeros_like(q_d)])
    x = desired.copy()
    y, h = forward(W1, W2, x)
    history = []
    for _ in range(steps):
        Err = desired - plant(y + desired)
        eps, eps_dot, eps_ddot = _split(Err, 3)
        history.append((eps.copy(), eps_ddot + PAPER_KD * eps_dot + PAPER_KP * eps))
        g = output_error(eps, eps_dot, eps_ddot, PAPER_KP, PAPER_KD, form, 9)
        d1, d2 = backward(W2, x, h, g)
        momentum_step(W1, p1, d1, eta, alpha, out=p1)
        momentum_step(W2, p2, d2, eta, alpha, out=p2)
        y, h = forward(W1, W2, x)
    return history


def test_identity_plant_residual_form_zeroes_the_error_equation_residual():
    """Identity plant p = r + c: the residual form drives s = ε̈ + K_D ε̇ + K_P ε to zero.

    Because J has rank n, the network output only ever moves along U = [K_P⁻¹; K_D⁻¹; I]
    (W2 starts at 0 and every dW2 column lies in U's range), so y = U a and s → 0 fixes
    a = −V c / 3 with V = [K_P K_D I]. Then ε → V c /(3 K_P) − c_p ≠ 0: with this plant ε
    itself is *not* driven to zero — only the combination the residual form sees.
    """
    c = np.random.default_rng(5).normal(scale=0.1, size=(1, 9))
    hist = _online(lambda r: r + c, "residual", 1500)
    eps0, s0 = hist[0]
    eps_end, s_end = hist[-1]
    assert np.max(np.abs(s0)) > 1.0
    assert np.max(np.abs(s_end)) < 1e-9 * np.max(np.abs(s0))
    V = np.hstack([np.diag(PAPER_KP), np.diag(PAPER_KD), np.eye(N)])
    eps_limit = (c @ V.T) / (3 * PAPER_KP) - c[:, :N]
    np.testing.assert_allclose(eps_end, eps_limit, rtol=1e-8)
    assert np.max(np.abs(eps_end)) > 0.01


@pytest.mark.parametrize("form", ["residual", "literal"])
def test_quasi_static_eq15_plant_drives_eps_to_zero(form):
    """Steady state of eq. 7 under a constant disturbance δ (rad/s²), q̇ = q̈ = 0:
    q = q_r + K_P⁻¹(K_D q̇_r + q̈_r − δ). Learning must reach Ψ_B = δ (eq. 11), i.e. ε = 0."""
    delta = np.array([[5.0, -3.0, 8.0]])

    def plant(r):
        q = r[:, :N] + (PAPER_KD * r[:, N:2 * N] + r[:, 2 * N:] - delta) / PAPER_KP
        return np.hstack([q, np.zeros_like(q), np.zeros_like(q)])

    hist = _online(plant, form, 600)
    eps0 = np.max(np.abs(hist[0][0]))
    assert eps0 > 0.05  # rad: the disturbance really is felt before learning
    assert np.max(np.abs(hist[-1][0])) < 1e-8 * eps0
    assert np.max(np.abs(hist[100][0])) < 0.1 * eps0  # and it converges fast, not just eventually
