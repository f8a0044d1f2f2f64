# The torque-level NN compensator the paper compares its schemes with (Ishiguro et al., ref. [4]):
# the same network and inputs as the prefilter, its n outputs joint torques added to the
# computed-torque output, trained on D̂(q)⁻¹(ε̈ + K_D ε̇ + K_P ε) (see NNTorqueCompensator).
name: scheme_torque
description: NN torque compensation of computed torque (ref. [4]) on the circle
extends: ct_only.yaml
blocks:
  nn:
    type: NNTorqueCompensator
    params: {hidden: 6, activation: tanh, eta: 0.5623413251903491, alpha: 0.9, gradient: residual,
             K_P: 100.0, K_D: 20.0}   # η = 10^-0.25: the fair comparison's best on the circle
  e_a:   {type: Sum, params: {signs: "+-"}}     # ε̈ = q̈_d − q̈ (q̈ from the plant's output)
  tau:   {type: Sum, params: {signs: "++"}}     # τ = τ_CT + τ_NN
wires:
  - traj.q_d -> nn.q_d
  - traj.qd_d -> nn.qd_d
  - traj.qdd_d -> nn.qdd_d, e_a.u1
  - plant.q -> nn.q
  - plant.qdd -> e_a.u2
  - e_p.y -> nn.eps
  - e_v.y -> nn.eps_dot
  - e_a.y -> nn.eps_ddot
  - ct.tau -> tau.u1
  - nn.tau -> tau.u2
  - tau.y -> plant.tau     # re-drives plant.tau (computed torque alone wired ct.tau there)
record: [nn.tau]
