name: cross_coupled_2x2
description: a 2x2 controller, each error feeding both loops (its drawing crosses two nets)
T: 0.01
blocks:
  r1: {type: Constant, params: {value: [1.0]}}
  r2: {type: Constant, params: {value: [2.0]}}
  e1: {type: Sum, params: {signs: "+-"}}
  e2: {type: Sum, params: {signs: "+-"}}
  k11: {type: Gain, params: {K: 1.0}}
  k12: {type: Gain, params: {K: 0.5}}
  k21: {type: Gain, params: {K: 0.2}}
  k22: {type: Gain, params: {K: 2.0}}
  u1: {type: Sum, params: {signs: "++"}}
  u2: {type: Sum, params: {signs: "++"}}
  p1: {type: LTISystem, params: {num: [1], den: [1, 1]}}
  p2: {type: LTISystem, params: {num: [1], den: [1, 2]}}
  z: {type: UnitDelay}
  sat: {type: Saturation, params: {lower: -1, upper: 1}}
wires:
  - r1.y -> e1.u1
  - r2.y -> e2.u1
  - p1.y -> e1.u2, z.u
  - p2.y -> e2.u2
  - e1.y -> k11.u, k21.u
  - e2.y -> k12.u, k22.u
  - k11.y -> u1.u1
  - k12.y -> u1.u2
  - k21.y -> u2.u1
  - k22.y -> u2.u2
  - u1.y -> sat.u
  - sat.y -> p1.u
  - u2.y -> p2.u
