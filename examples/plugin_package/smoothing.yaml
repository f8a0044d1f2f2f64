# A diagram that names a plugin's block type: `plugins:` lists the installed module that
# registers it (a module name, never a file). Run it with the package installed, or with
#   PYTHONPATH=examples/plugin_package/src blocks run examples/plugin_package/smoothing.yaml
name: smoothing
T: 0.01             # s
duration: 2.0       # s
plugins: [blocks_ema]
params: {alpha: 0.05}
blocks:
  wave:   {type: Sine, params: {amplitude: 1.0, frequency: 1.0}}
  smooth: {type: ExponentialAverage, params: {alpha: $alpha}}
wires:
  - wave.y -> smooth.u
record: [wave.y, smooth.y]
