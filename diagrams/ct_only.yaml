# Computed torque alone (eq. 2-3) on the true plant: q_r = q_d. The baseline of Table 1.
name: ct_only
description: computed-torque control of the PUMA 560 (10 kg payload, friction) on the circle
T: 0.005            # s (the paper's sampling time)
duration: 8.0       # s: two periods of the circle; metrics use the second
seed: 0
blocks:
  traj:  {type: CircleTrajectory, params: {radius: 0.15, period: 4.0}}
  ct:    {type: ComputedTorque, params: {K_P: 100.0, K_D: 20.0}}
  plant: {type: PumaPlant, params: {payload_mass: 10.0, coulomb: 5.0, viscous: 8.0, substeps: 5}}
  wrist: {type: WristPosition}
  e_p:   {type: Sum, params: {signs: "+-"}}     # ε = q_d − q
  e_v:   {type: Sum, params: {signs: "+-"}}     # ε̇ = q̇_d − q̇
wires:
  - traj.q_d -> ct.q_r, e_p.u1, plant.q_init
  - traj.qd_d -> ct.qd_r, e_v.u1, plant.qd_init
  - traj.qdd_d -> ct.qdd_r
  - plant.q -> ct.q, e_p.u2, wrist.q
  - plant.qd -> ct.qd, e_v.u2
  - ct.tau -> plant.tau
record: [traj.q_d, traj.qd_d, traj.x_d, plant.q, plant.qd, wrist.x, e_p.y, e_v.y, ct.tau]
limits: {e_p.y: 2.0}   # rad: a tracking error this large means the run has diverged
sweep:   # what `blocks sweep` measures: the paper's E_p, E_v, E_c over the run's second half
  metrics: {Ep: traj.q_d - plant.q, Ev: traj.qd_d - plant.qd, Ec: traj.x_d - wrist.x}
