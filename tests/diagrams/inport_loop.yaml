# first_order_loop.yaml with its reference set from outside (an Inport), for the exported FMU's
# inputs: y[n+1] = y[n] + T·k·(r[n] − y[n]), e = r − y.
name: inport_loop
description: an external reference tracked through a gain and an integrator (toolkit tests)
T: 0.01           # s
duration: 1.0     # s
seed: 0
blocks:
  r: {type: Inport, params: {width: 2, value: [0.5, 0.0]}}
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
