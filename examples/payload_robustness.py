"""How much payload can computed torque alone take? The CT loop of ct_only.yaml (nominal model:
no payload) linearised along the circle, for payloads of 10, 50 and 100 kg.

    python examples/payload_robustness.py

For each mass it prints the largest spectral radius of the one-step map along one period of
the trajectory (< 1: every linearisation is stable) and, from a real run, E_p of the second
cycle, so the linear verdict can be compared with the nonlinear loop.
"""
from pathlib import Path

import numpy as np

import blocks
from blocks.jung_hsia.analysis import arm_loop
from blocks.jung_hsia.experiments.metrics import tracking_metrics

ROOT = Path(__file__).resolve().parents[1]
d = blocks.load_diagram(ROOT / "diagrams/ct_only.yaml")
parts = arm_loop.find_loop(d)
masses = [10.0, 50.0, 100.0]
sweep = arm_loop.payload_sweep(d, parts, masses, n_points=32)
for m, r in zip(masses, sweep["spectral_radius"]):
    run = blocks.load_diagram(ROOT / "diagrams/ct_only.yaml", [f"plant.payload_mass={m}"])
    res = blocks.Simulator(run, engine="compiled").run(run.duration)
    Ep = tracking_metrics(res, 800, 1599, batch=0)["Ep"]
    print(f"payload {m:5.1f} kg: max spectral radius {r:.6f} ({'stable' if r < 1 else 'UNSTABLE'}), "
          f"E_p = {Ep:.4g} rad^2")
first = sweep["first_unstable_mass"]
print("computed torque alone is stable at every mass tried" if first is None else
      f"computed torque alone loses stability at {first:g} kg")
