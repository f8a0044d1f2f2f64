# Scheme C with the NN outputs used directly as references (like Scheme A; Figure 3's caption
# calls it an inverse structure): q_r = φ_p, q̇_r = φ_d, q̈_r = φ_a.
name: scheme_c_direct
extends: scheme_c.yaml
remove: [r_p, r_v, r_a]
wires:
  - nn.phi_p -> ct.q_r
  - nn.phi_d -> ct.qd_r
  - phi_a.y -> ct.qdd_r
