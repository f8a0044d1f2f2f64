# Scheme C (Figure 3): the NN outputs φ_p, φ_d only; φ_a = (φ_d(t) − φ_d(t−1))/T by a
# Differencer (eq. 19); trained on ε, ε̇ with the 2×2 J of eq. 17. Outputs are added to the
# desired trajectory (as in Scheme B); to use them directly (as in Scheme A) wire
# nn.phi_p -> ct.q_r, nn.phi_d -> ct.qd_r, phi_a.y -> ct.qdd_r instead.
name: scheme_c
description: NN inverse control, Scheme C, on the circle (Table 1)
extends: scheme_b.yaml
remove: [e_a]
blocks:
  nn:    {params: {phi: pd, eta: 0.05}}
  phi_a: {type: Differencer}
wires:
  - nn.phi_d -> phi_a.u
  - phi_a.y -> r_a.u2
record: [phi_a.y]
