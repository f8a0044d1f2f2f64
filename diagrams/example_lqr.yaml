# Three double integrators (6 states) under discrete LQR state feedback, tracking a step.
# Run it:  blocks run diagrams/example_lqr.yaml --out results/example
name: example_lqr
description: LQR set-point tracking of three double integrators (the scheduler benchmark's loop)
T: 0.005          # s
duration: 8.0     # s
seed: 0
blocks:
  ref:
    type: Step
    params: {time: 0.5, before: [0, 0, 0, 0, 0, 0], after: [1, 0, -0.5, 0, 0.25, 0]}
  err:
    type: Sum
    params: {signs: "+-"}
  K:
    type: Gain
    # K = control.dlqr(c2d(plant), Q = I, R = I), rounded
    params:
      K: [[0.9957, 1.7271, 0, 0, 0, 0],
          [0, 0, 0.9957, 1.7271, 0, 0],
          [0, 0, 0, 0, 0.9957, 1.7271]]
  plant:
    type: LTISystem
    params:
      # dx/dt = A x + B u, y = x: three double integrators, discretised with ZOH at T
      A: [[0, 1, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0], [0, 0, 0, 1, 0, 0],
          [0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 1], [0, 0, 0, 0, 0, 0]]
      B: [[0, 0, 0], [1, 0, 0], [0, 0, 0], [0, 1, 0], [0, 0, 0], [0, 0, 1]]
      C: [[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0],
          [0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 1]]
wires:
  - ref.y -> err.u1
  - plant.y -> err.u2
  - err.y -> K.u
  - K.y -> plant.u
record: [ref.y, plant.y, K.y]
limits: {plant.y: 1.0e3}
sweep:   # what `blocks sweep` measures, over the whole run (the step is at 0.5 s)
  metrics:
    E: ref.y - plant.y   # Σ‖r − x‖²: the tracking error's squares, summed over the ticks
    U: K.y               # Σ‖u‖²: the control effort's
  window: [0.0, 8.0]     # s
