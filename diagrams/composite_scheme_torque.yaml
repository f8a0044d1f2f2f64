# The torque-level NN compensator on the composite trajectory of Table 2.
name: composite_scheme_torque
extends: scheme_torque.yaml
duration: 32.0      # s: two periods of 16 s; metrics use the second
blocks:
  traj: {type: CompositeTrajectory, params: {radius: 0.15, period: 16.0}}
  nn:   {params: {eta: 0.31622776601683794}}   # 10^-0.5: the fair comparison's best on this path
