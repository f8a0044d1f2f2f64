"""Output error of the NN prefilter under the linear plant model (paper eq. 15-17, Section V).

The plant (computed-torque-controlled robot) is approximated by the ideal error equation
eq. 15, (q̈_r − q̈) + K_D(q̇_r − q̇) + K_P(q_r − q) = 0, whose partial derivatives give the
Jacobian of eq. 17 from the references r = (q_r, q̇_r, q̈_r) to the response p = (q, q̇, q̈)::

        [ I          K_P⁻¹K_D   K_P⁻¹ ]     [ K_P⁻¹ ]
    J = [ K_D⁻¹K_P   I          K_D⁻¹ ]  =  [ K_D⁻¹ ] · [ K_P  K_D  I ]  =  U·V
        [ K_P        K_D        I     ]     [ I     ]

Note that J factors as U·V, so it has rank n (not 3n): either form of the output error moves
the network along only n directions out of 3n. Scheme C (outputs φ_p, φ_d only) uses the
leading 2×2 blocks, J_C = [K_P⁻¹; K_D⁻¹]·[K_P K_D], likewise of rank n.

With ℰ = [ε; ε̇; ε̈] (rad, rad/s, rad/s²) two output errors g = −∂E/∂y are offered:

* ``'literal'``: g = Jᵀ ℰ, eq. 16 exactly as printed; it is the true −∂E/∂r, E = ½‖ℰ‖², when
  the plant responds as p = J r + c. Its entries mix units (ε/K_P is rad·s²).
* ``'residual'``: g = J ℰ = U·(ε̈ + K_D ε̇ + K_P ε): the error-equation residual (rad/s²), mapped
  back to each output in that output's own units (K_P⁻¹ → rad, K_D⁻¹ → rad/s). Driving it to
  zero is the convergence condition Ψ = δ of eq. 9/11. It is the true −∂E/∂r when the plant
  responds as p = Jᵀ r + c.

For the paper's gains (K_P = 100, K_D = 20) J is far from symmetric, so the two forms differ.

Gains: ``K_P`` (1/s²) and ``K_D`` (1/s) are diagonal gain vectors of shape (n,) — the fast
path — or full (n, n) positive-definite matrices; :func:`output_error` also takes one diagonal
per batch row, (batch, n), with ``per_row=True`` (a sweep over K_P, K_D).
"""
from __future__ import annotations

import numpy as np

__all__ = ["FORMS", "plant_jacobian", "output_error"]

FORMS = ("literal", "residual")


def _gains(K_P, K_D, per_row: bool = False) -> tuple[np.ndarray, np.ndarray, int, bool]:
    K_P = np.asarray(K_P, dtype=float)
    K_D = np.asarray(K_D, dtype=float)
    if K_P.shape != K_D.shape:
        raise ValueError(f"K_P and K_D must have the same shape, got {K_P.shape} and {K_D.shape}")
    if per_row:  # (batch, n) is ambiguous with (n, n) matrices, so the caller says which
        if K_P.ndim != 2:
            raise ValueError(f"per-row gains must be (batch, n) diagonals, got {K_P.shape}")
        return K_P, K_D, K_P.shape[1], True
    if K_P.ndim == 1:
        return K_P, K_D, K_P.shape[0], True
    if K_P.ndim == 2 and K_P.shape[0] == K_P.shape[1]:
        return K_P, K_D, K_P.shape[0], False
    raise ValueError(f"gains must be diagonal vectors (n,) or square matrices (n, n), got {K_P.shape}")


def _blocks_per_joint(n_outputs: int, n: int) -> int:
    if n_outputs == 3 * n:
        return 3
    if n_outputs == 2 * n:
        return 2
    raise ValueError(f"n_outputs must be 3n (Schemes A/B) or 2n (Scheme C) with n = {n}, got {n_outputs}")


def plant_jacobian(K_P, K_D, n_outputs: int) -> np.ndarray:
    """Explicit plant Jacobian J = ∂(q, q̇, q̈)/∂(q_r, q̇_r, q̈_r) of eq. 17.

    Parameters
    ----------
    K_P, K_D : (n,) diagonal gains or (n, n) matrices (1/s², 1/s).
    n_outputs : 3n for Schemes A/B (returns the 3n×3n J of eq. 17), 2n for Scheme C (returns
        the 2n×2n J_C = [[I, K_P⁻¹K_D], [K_D⁻¹K_P, I]] of the (φ_p, φ_d) outputs).

    Returns
    -------
    J : (n_outputs, n_outputs); J[i, j] = ∂p_i/∂r_j with blocks ordered (position, velocity,
        acceleration).
    """
    K_P, K_D, n, diag = _gains(K_P, K_D)
    nb = _blocks_per_joint(n_outputs, n)
    if diag:
        K_P, K_D = np.diag(K_P), np.diag(K_D)
    I = np.eye(n)
    KPi = np.linalg.inv(K_P)
    KDi = np.linalg.inv(K_D)
    blocks = [
        [I, KPi @ K_D, KPi],
        [KDi @ K_P, I, KDi],
        [K_P, K_D, I],
    ]
    return np.block([row[:nb] for row in blocks[:nb]])


def output_error(eps, eps_dot, eps_ddot, K_P, K_D, form: str, n_outputs: int, *, out=None,
                 per_row: bool = False) -> np.ndarray:
    """Output error g = −∂E/∂y fed to :func:`blocks.jung_hsia.nn.network.backward` (eq. 16-17).

    Parameters
    ----------
    eps : (batch, n)       position tracking error ε = q_d − q (rad).
    eps_dot : (batch, n)   velocity error ε̇ = q̇_d − q̇ (rad/s).
    eps_ddot : (batch, n) or None
        Acceleration error ε̈ = q̈_d − q̈ (rad/s²); required for n_outputs = 3n, ignored for
        Scheme C (n_outputs = 2n).
    K_P, K_D : (n,) diagonal gains or (n, n) matrices (1/s², 1/s).
    form : 'literal' (g = Jᵀℰ, eq. 16 as printed) or 'residual' (g = Jℰ); see module doc.
    n_outputs : 3n (outputs φ_p, φ_d, φ_a) or 2n (Scheme C: φ_p, φ_d).
    out : (batch, n_outputs), optional preallocated result.
    per_row : K_P, K_D are (batch, n): row b's diagonal gains are K_P[b], K_D[b].

    Returns
    -------
    g : (batch, n_outputs), blocks ordered like the network outputs (φ_p, φ_d[, φ_a]).

    Under the linear model for Schemes A/B (diagonal gains, per joint):

    * literal:  m = ε/K_P + ε̇/K_D + ε̈,  g = [K_P m; K_D m; m]
    * residual: s = ε̈ + K_D ε̇ + K_P ε,  g = [s/K_P; s/K_D; s]

    and for Scheme C, m = ε/K_P + ε̇/K_D, g = [K_P m; K_D m] and s = K_P ε + K_D ε̇,
    g = [s/K_P; s/K_D].
    """
    if form not in FORMS:
        raise ValueError(f"form must be one of {FORMS}, got {form!r}")
    K_P, K_D, n, diag = _gains(K_P, K_D, per_row)
    nb = _blocks_per_joint(n_outputs, n)
    eps = np.asarray(eps, dtype=float)
    eps_dot = np.asarray(eps_dot, dtype=float)
    if eps.shape[-1] != n or eps_dot.shape != eps.shape:
        raise ValueError(f"eps and eps_dot must both be (batch, {n}), got {eps.shape} and {eps_dot.shape}")
    if nb == 3:
        if eps_ddot is None:
            raise ValueError("eps_ddot is required when n_outputs = 3n (Schemes A/B)")
        eps_ddot = np.asarray(eps_ddot, dtype=float)
        if eps_ddot.shape != eps.shape:
            raise ValueError(f"eps_ddot must be {eps.shape}, got {eps_ddot.shape}")
    if out is None:
        out = np.empty(eps.shape[:-1] + (n_outputs,))
    # J = U·V (rank n): both forms need one n-vector per row, then n-by-n blocks, which
    # is cheaper than a 3n×3n product and, for diagonal gains, element-wise.
    if diag:
        if form == "literal":
            # Jᵀℰ = Vᵀ(Uᵀℰ): m = Uᵀℰ, then scale by the blocks of V = [K_P, K_D, I].
            m = eps / K_P
            m += eps_dot / K_D
            if nb == 3:
                m += eps_ddot
            np.multiply(m, K_P, out=out[..., :n])
            np.multiply(m, K_D, out=out[..., n:2 * n])
        else:
            # Jℰ = U(Vℰ): s = Vℰ is the residual of the ideal error equation eq. 5.
            m = eps * K_P
            m += eps_dot * K_D
            if nb == 3:
                m += eps_ddot
            np.divide(m, K_P, out=out[..., :n])
            np.divide(m, K_D, out=out[..., n:2 * n])
    else:
        # Row-vector form of the same products: (A v)ᵀ = vᵀ Aᵀ.
        KPi = np.linalg.inv(K_P)
        KDi = np.linalg.inv(K_D)
        if form == "literal":
            m = eps @ KPi + eps_dot @ KDi
            if nb == 3:
                m += eps_ddot
            np.matmul(m, K_P, out=out[..., :n])
            np.matmul(m, K_D, out=out[..., n:2 * n])
        else:
            m = eps @ K_P.T + eps_dot @ K_D.T
            if nb == 3:
                m += eps_ddot
            np.matmul(m, KPi.T, out=out[..., :n])
            np.matmul(m, KDi.T, out=out[..., n:2 * n])
    if nb == 3:
        out[..., 2 * n:] = m
    return out
