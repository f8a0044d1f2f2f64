# Scheme A on the composite trajectory of Table 2 (our definition: see CompositeTrajectory).
name: composite_scheme_a
extends: scheme_a.yaml
duration: 32.0      # s: two periods of 16 s; metrics use the second
blocks:
  traj: {type: CompositeTrajectory, params: {radius: 0.15, period: 16.0}}
  nn:   {params: {eta: 0.005}}
