params: {K_P: 1.0, K_I: 0.5}
blocks:
  e:   {type: Inport, params: {width: 2}}
  p:   {type: Gain, params: {K: $K_P}}
  ki:  {type: Gain, params: {K: $K_I}}
  i:   {type: Integrator}
  sum: {type: Sum, params: {signs: "++"}}
  y:   {type: Outport}
wires:
  - e.y -> p.u, ki.u
  - ki.y -> i.u
  - p.y -> sum.u1
  - i.y -> sum.u2
  - sum.y -> y.u
