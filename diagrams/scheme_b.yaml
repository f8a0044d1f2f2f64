# Scheme B (Figure 2): the NN outputs are added to the desired trajectory,
# q_r = q_d + φ_p, q̇_r = q̇_d + φ_d, q̈_r = q̈_d + φ_a.
name: scheme_b
description: NN inverse control, Scheme B, on the circle (Table 1)
extends: scheme_a.yaml
blocks:
  nn:  {params: {eta: 0.06}}
  r_p: {type: Sum, params: {signs: "++"}}
  r_v: {type: Sum, params: {signs: "++"}}
  r_a: {type: Sum, params: {signs: "++"}}
wires:
  - traj.q_d -> r_p.u1
  - traj.qd_d -> r_v.u1
  - traj.qdd_d -> r_a.u1
  - nn.phi_p -> r_p.u2
  - nn.phi_d -> r_v.u2
  - nn.phi_a -> r_a.u2
  - r_p.y -> ct.q_r        # re-drives ct.q_r (Scheme A wired nn.phi_p there)
  - r_v.y -> ct.qd_r
  - r_a.y -> ct.qdd_r
