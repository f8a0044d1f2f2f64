# A PI loop around a discrete first-order plant, its controller a subsystem (lib/controller.yaml).
name: pi_loop
T: 0.01
duration: 2.0
params: {gain: 2.0}                    # a shared parameter of this diagram: --set gain=3
blocks:
  ref:   {type: Step, params: {time: 0.0, after: [1.0]}}
  err:   {type: Sum, params: {signs: "+-"}}
  ctl:   {type: Subsystem, params: {diagram: lib/controller.yaml, K: $gain}}
  plant: {type: LTISystem, params: {A: [[0.99]], B: [[0.01]], C: [[1.0]], D: [[0.0]], domain: discrete}}
wires:
  - ref.y -> err.u1
  - plant.y -> err.u2
  - err.y -> ctl.e                     # the subsystem's ports: ctl.<Inport>, ctl.<Outport>
  - ctl.u -> plant.u
record: [plant.y, ctl.u, ctl/i.y]
