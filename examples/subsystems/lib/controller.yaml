# A PI controller as a subsystem file: input e (the error), output u. T is left out: it runs at
# the including diagram's. Alone (`blocks check` needs a T: --set T=0.01) it is the controller.
params: {K: 1.0, K_I: 0.5}             # its parameters, with defaults (Simulink's mask)
blocks:
  e:  {type: Inport, params: {width: 1}}
  p:  {type: Gain, params: {K: $K}}    # a reference: the value of parameter K
  ki: {type: Gain, params: {K: $K_I}}
  i:  {type: Integrator}               # forward Euler: x[k+1] = x[k] + T·u[k]
  s:  {type: Sum, params: {signs: "++"}}
  u:  {type: Outport}
wires:
  - e.y -> p.u, ki.u
  - ki.y -> i.u
  - p.y -> s.u1
  - i.y -> s.u2
  - s.y -> u.u
