# The plugin's Pendulum (a control.nlsys registered as a block type) under a discrete PD law:
# the law runs every 5 ticks (0.05 s) and its torque is held in between, while the pendulum is
# integrated by the solver across the ticks. Run it with the package installed, or with
#   PYTHONPATH=examples/plugin_package/src blocks run examples/plugin_package/pendulum.yaml
name: pendulum_pd
T: 0.01             # s
duration: 3.0       # s
solver: {method: DOP853, rtol: 1.0e-10, atol: 1.0e-12}
plugins: [blocks_ema]
params: {length: 0.5}
blocks:
  ref:  {type: Constant, params: {value: [0.5, 0.0]}}       # θ = 0.5 rad, at rest
  err:  {type: Sum, params: {signs: "+-"}}
  pd:                                                        # τ = 8·(θ_ref − θ) − 1.5·ω, N·m
    type: Gain
    every: 5
    params: {K: [[8.0, 1.5]]}
  plant: {type: Pendulum, params: {length: $length, x0: [1.0, 0.0]}}
wires:
  - ref.y -> err.u1
  - plant.y -> err.u2
  - err.y -> pd.u
  - pd.y -> plant.u
record: [pd.y, plant.y]
