# Scheme B with ε̈ formed from a backward difference of the measured q̇ (eq. 19 style)
# instead of the plant's q̈ output: ε̈ = q̈_d − (q̇[k] − q̇[k−1])/T.
name: scheme_b_eps_ddot_differenced
extends: scheme_b.yaml
blocks:
  qdd_est: {type: Differencer}
wires:
  - plant.qd -> qdd_est.u
  - qdd_est.y -> e_a.u2      # re-drives e_a.u2 (was plant.qdd)
