# The mutation test's diagram with subsystems (nested, with parameters) and a plugin's type
# (examples/plugin_package); tests/io/test_mutation.py corrupts this file and those it includes.
name: nested_loop
T: 0.01
duration: 0.5
plugins: [blocks_ema]
params: {gain: 2.0, alpha: 0.2}
blocks:
  ref:  {type: Step, params: {time: 0.1, after: [1.0, -1.0]}}
  e:    {type: Sum, params: {signs: "+-"}}
  ctl:  {type: Subsystem, params: {diagram: lib/controller.yaml, K: $gain, alpha: $alpha}}
  plant: {type: LTISystem, params: {A: [[0.9, 0.0], [0.0, 0.8]], B: [[0.1, 0.0], [0.0, 0.2]],
                                    C: [[1.0, 0.0], [0.0, 1.0]], D: [[0.0, 0.0], [0.0, 0.0]]}}
wires:
  - ref.y -> e.u1
  - plant.y -> e.u2
  - e.y -> ctl.err
  - ctl.u -> plant.u
record: [ref.y, plant.y, ctl.u, ctl/pi/i.y]
limits: {plant.y: 100.0}
