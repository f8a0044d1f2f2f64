# Computed torque alone on the composite trajectory of Table 2.
name: composite_ct_only
extends: ct_only.yaml
duration: 32.0      # s: two periods of 16 s
blocks:
  traj: {type: CompositeTrajectory, params: {radius: 0.15, period: 16.0}}
