# PI speed control of a DC motor (armature voltage in, shaft speed out), sampled at 100 Hz.
# Motor: J = 0.01 kg m², b = 0.1 N m s, K = 0.01 N m/A (= V s/rad), R = 1 Ω, L = 0.5 H:
#   ω(s)/V(s) = K / ((J s + b)(L s + R) + K²) = 0.01 / (0.005 s² + 0.06 s + 0.1001)  rad/s per V
# PI: u = K_p e + K_i ∫e dt (trapezoidal), clipped to the ±12 V supply; a 0.5 rad/s step at
# 0.1 s saturates the supply until about 0.3 s (≈ 5 V holds it after).
# Run it:      blocks run examples/dc_motor_pi.yaml --out results/dc_motor
# Analyse it:  blocks analyze examples/dc_motor_pi.yaml --loop motor.u --io ref.y:motor.y --io ref.y:err.y
name: dc_motor_pi
description: PI speed loop of a DC motor with a ±12 V supply
T: 0.01           # s
duration: 3.0     # s
seed: 0
blocks:
  ref:   {type: Step, params: {time: 0.1, before: 0.0, after: 0.5}}   # rad/s
  err:   {type: Sum, params: {signs: "+-"}}                           # e = ω_ref − ω, rad/s
  kp:    {type: Gain, params: {K: 30.0}}                              # V per rad/s
  ki:    {type: Gain, params: {K: 60.0}}                              # V per rad
  integ: {type: Integrator, params: {method: trapezoidal}}            # ∫ K_i e dt, V
  pi:    {type: Sum, params: {signs: "++"}}                           # V
  supply: {type: Saturation, params: {lower: -12.0, upper: 12.0}}    # V
  motor:
    type: LTISystem
    params: {num: [0.01], den: [0.005, 0.06, 0.1001], method: zoh}    # rad/s per V
wires:
  - ref.y -> err.u1
  - motor.y -> err.u2
  - err.y -> kp.u, ki.u
  - ki.y -> integ.u
  - kp.y -> pi.u1
  - integ.y -> pi.u2
  - pi.y -> supply.u
  - supply.y -> motor.u
record: [ref.y, motor.y, err.y, pi.y, supply.y]
