# The Scheme B controller alone (trajectory, NN prefilter, CT law): scheme_b.yaml without its
# plant and wrist, the plant's outputs q, q̇, q̈ coming in through Inports and the torque going
# out through an Outport (with the desired q_d, q̇_d the plant starts from). Its blocks keep
# scheme_b's names, so the NN draws the same weights from the seed (a block's random stream is
# keyed by its name): driven by the q, q̇, q̈ of `blocks run diagrams/scheme_b.yaml` it gives
# that run's τ bit for bit (tests/fmu/test_controller_fmu.py). As an FMU:
#   blocks export-fmu diagram diagrams/scheme_b_controller.yaml -o SchemeBController.fmu
name: scheme_b_controller
description: the Scheme B controller (trajectory, NN prefilter, CT law) of scheme_b.yaml
extends: scheme_b.yaml
remove: [plant, wrist]
blocks:
  q:    {type: Inport, params: {width: 3}}   # rad: the plant's joint angles
  qd:   {type: Inport, params: {width: 3}}   # rad/s
  qdd:  {type: Inport, params: {width: 3}}   # rad/s²
  tau:  {type: Outport}                      # N·m: the torque for the plant, this tick
  q_d:  {type: Outport}                      # rad: the desired trajectory (the plant starts on it)
  qd_d: {type: Outport}                      # rad/s
wires:
  - q.y -> ct.q, e_p.u2
  - qd.y -> ct.qd, e_v.u2
  - qdd.y -> e_a.u2
  - ct.tau -> tau.u
  - traj.q_d -> q_d.u
  - traj.qd_d -> qd_d.u
sweep:   # E_p, E_v of its own errors ε = q_d − q, ε̇ (scheme_b's name the plant, which is not here)
  metrics: {Ep: e_p.y, Ev: e_v.y}
