# PI on a smoothed error: the error through the plugin's ExponentialAverage, then lib/pi.yaml.
params: {K: 1.0, alpha: 0.5}
blocks:
  err:    {type: Inport, params: {width: 2}}
  smooth: {type: ExponentialAverage, params: {alpha: $alpha}}
  pi:     {type: Subsystem, params: {diagram: pi.yaml, K_P: $K}}
  u:      {type: Outport, params: {width: 2}}
wires:
  - err.y -> smooth.u
  - smooth.y -> pi.e
  - pi.y -> u.u
