# Scheme A (Figure 1): the NN outputs are the plant's references, q_r = φ_p, q̇_r = φ_d, q̈_r = φ_a.
name: scheme_a
description: NN inverse control, Scheme A, on the circle (Table 1)
T: 0.005            # s
duration: 8.0       # s: two periods; metrics use the second
seed: 0
# the CT law's gains (eq. 3), which the NN's plant Jacobian J assumes (eq. 17): one value for
# both, so `--set K_P=50` changes the two together
params: {K_P: 100.0, K_D: 20.0}   # 1/s², 1/s
blocks:
  traj:  {type: CircleTrajectory, params: {radius: 0.15, period: 4.0}}
  nn:
    type: NNPrefilter
    params: {phi: pda, hidden: 6, activation: tanh, eta: 0.006, alpha: 0.9,
             gradient: residual, K_P: $K_P, K_D: $K_D}
  ct:    {type: ComputedTorque, params: {K_P: $K_P, K_D: $K_D}}
  plant: {type: PumaPlant, params: {payload_mass: 10.0, coulomb: 5.0, viscous: 8.0, substeps: 5}}
  wrist: {type: WristPosition}
  e_p:   {type: Sum, params: {signs: "+-"}}     # ε = q_d − q
  e_v:   {type: Sum, params: {signs: "+-"}}     # ε̇ = q̇_d − q̇
  e_a:   {type: Sum, params: {signs: "+-"}}     # ε̈ = q̈_d − q̈ (q̈ from the plant's output)
wires:
  - traj.q_d -> nn.q_d, e_p.u1, plant.q_init
  - traj.qd_d -> nn.qd_d, e_v.u1, plant.qd_init
  - traj.qdd_d -> nn.qdd_d, e_a.u1
  - plant.q -> ct.q, e_p.u2, wrist.q
  - plant.qd -> ct.qd, e_v.u2
  - plant.qdd -> e_a.u2
  - e_p.y -> nn.eps
  - e_v.y -> nn.eps_dot
  - e_a.y -> nn.eps_ddot
  - nn.phi_p -> ct.q_r
  - nn.phi_d -> ct.qd_r
  - nn.phi_a -> ct.qdd_r
  - ct.tau -> plant.tau
record: [traj.q_d, traj.qd_d, traj.x_d, plant.q, plant.qd, wrist.x, e_p.y, e_v.y,
         nn.phi_p, nn.phi_d, ct.tau]
limits: {e_p.y: 2.0}   # rad
sweep:   # what `blocks sweep` measures: the paper's E_p, E_v, E_c over the run's second half
  metrics: {Ep: traj.q_d - plant.q, Ev: traj.qd_d - plant.qd, Ec: traj.x_d - wrist.x}
