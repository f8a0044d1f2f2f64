# A sampled-data loop (python-control's "simulating interconnections of systems" example):
# the continuous plant 0.5/(0.1 s + 1) under the discrete controller 1/(z - 0.9) at 0.1 s,
# on a base tick of 0.02 s. The plant is integrated between ticks (method: continuous); the
# controller's output is held over its 0.1 s samples (zero-order hold).
# Run it:  blocks run diagrams/sampled_data.yaml --out results/sampled_data
name: sampled_data
description: continuous first-order plant under a discrete controller at 0.1 s (hybrid)
T: 0.02           # s: the base tick, at which the plant's output is recorded
duration: 4.0     # s
solver: {method: RK45, rtol: 1.0e-10, atol: 1.0e-12}
blocks:
  ref:
    type: Step
    params: {time: 0.0, before: 0.0, after: 1.0}
  err:
    type: Sum
    params: {signs: "+-"}
  controller:
    type: LTISystem
    every: 5      # runs at 5 T = 0.1 s, its output held in between
    params: {num: [1.0], den: [1.0, -0.9], domain: discrete}
  plant:
    type: LTISystem
    params: {num: [0.5], den: [0.1, 1.0], method: continuous}
wires:
  - ref.y -> err.u1
  - plant.y -> err.u2
  - err.y -> controller.u
  - controller.y -> plant.u
record: [ref.y, controller.y, plant.y]
