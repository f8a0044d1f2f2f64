"""Export a diagram to python-control and analyse it there: the LQR example.

    python examples/lqr_to_control.py

`blocks.to_control(d, linear=True)` gives the exact closed loop of example_lqr.yaml as a
control.StateSpace (inputs: the step source's six values). python-control then gives its poles
and damping, checks the diagram's rounded gain against control.dlqr, and simulates it; the
simulation equals the scheduler's run.
"""
from pathlib import Path

import control
import numpy as np

import blocks

ROOT = Path(__file__).resolve().parents[1]
d = blocks.load_diagram(ROOT / "diagrams/example_lqr.yaml")
loop = blocks.to_control(d, linear=True)
print(f"exported: {loop.nstates} states, inputs {loop.input_labels[:2]}..., dt = {loop.dt} s")

wn, zeta, poles = control.damp(loop, doprint=False)
print("closed-loop poles (z):", ", ".join(f"{p.real:.6f}{p.imag:+.6f}j" for p in poles[::2]))
print(f"slowest: wn = {wn.min():.4f} rad/s, zeta = {zeta[np.argmin(wn)]:.4f}")

plant = d.blocks["plant"]
P = control.c2d(control.ss(plant.A, plant.B, plant.C, 0), d.T, method="zoh")
K, _, _ = control.dlqr(P.A, P.B, np.eye(6), np.eye(3))
K_diagram = np.asarray(d.blocks["K"].K)
print(f"max |K_diagram - dlqr K| = {np.abs(K_diagram - K).max():.2e} (the diagram's gain is rounded)")

steps = int(round(d.duration / d.T))
t = np.arange(steps) * d.T
r = np.where(t >= 0.5 - 1e-9, 1.0, 0.0)[None, :] * np.array([1, 0, -0.5, 0, 0.25, 0])[:, None]
y = control.forced_response(loop, t, r).outputs
res = blocks.Simulator(d).run(d.duration)
gap = np.abs(y[6:12] - res.row("plant.y").T).max()
print(f"python-control simulation vs the scheduler: max |difference| = {gap:.2e}")
print(f"final position of axis 1: {y[6, -1]:.6f} (reference 1)")
