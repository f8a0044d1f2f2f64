# Scheme B with its controller as a co-simulation FMU: the plant native, the controller (the
# trajectory, NN prefilter and CT law of scheme_b_controller.yaml) an FMU block reading the FMU
# exported from that diagram. It equals `blocks run diagrams/scheme_b.yaml` (q over the whole
# run, FMI 2 and 3; tests/fmu/test_controller_fmu.py). Build the FMU first, in the project folder:
#   blocks export-fmu diagram diagrams/scheme_b_controller.yaml -o fmu/build/scheme_b_controller.fmu
# (or point at another: --set ctl.path=/some/where.fmu)
name: scheme_b_controller_fmu
description: NN inverse control, Scheme B, with the controller as a co-simulation FMU
extends: scheme_b.yaml
remove: [traj, nn, ct, e_p, e_v, e_a, r_p, r_v, r_a]
blocks:
  ctl:
    type: FMU
    params: {path: ../fmu/build/scheme_b_controller.fmu}   # relative to this file
wires:
  - plant.q -> ctl.q
  - plant.qd -> ctl.qd
  - plant.qdd -> ctl.qdd
  - ctl.tau -> plant.tau
  - ctl.q_d -> plant.q_init
  - ctl.qd_d -> plant.qd_init
record: [ctl.q_d, ctl.qd_d, ctl.tau]
sweep:
  metrics: {Ep: ctl.q_d - plant.q, Ev: ctl.qd_d - plant.qd}
