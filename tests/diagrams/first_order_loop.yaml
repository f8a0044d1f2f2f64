# A first-order loop of library blocks, for the toolkit's tests without the study: y follows the
# constant r through the gain k, y[n+1] = y[n] + T·k·(r − y[n]), so that 0 < k < 2/T = 200 /s is
# stable and k = 300 /s doubles the error every tick (it leaves its limit at tick 7). Every block
# has tick ops: the compiled engine runs it in its native tick runner.
name: first_order_loop
description: a constant tracked through a gain and an integrator (toolkit tests)
T: 0.01           # s
duration: 2.0     # s
seed: 0
blocks:
  r: {type: Constant, params: {value: [1.0, -0.5]}}
  e: {type: Sum, params: {signs: "+-"}}
  k: {type: Gain, params: {K: 5.0}}          # 1/s
  y: {type: Integrator, params: {width: 2}}
wires:
  - r.y -> e.u1
  - y.y -> e.u2
  - e.y -> k.u
  - k.y -> y.u
record: [e.y, y.y]
limits: {e.y: 100.0}
sweep:   # what `blocks sweep` measures, over the run's second half (the default window)
  metrics:
    E: r.y - y.y   # Σ‖r − y‖²
    U: k.y         # Σ‖k·e‖²
