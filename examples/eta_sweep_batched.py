"""Run Scheme B for several learning rates in one batched pass (one batch row per η).

Usage: python examples/eta_sweep_batched.py
"""
import numpy as np

import blocks
from blocks import Simulator
from blocks.jung_hsia.experiments.metrics import tracking_metrics

ETAS = [0.01, 0.03, 0.06]

diagram = blocks.load_diagram("diagrams/scheme_b.yaml", [f"nn.eta={ETAS}"])
results = Simulator(diagram, batch=len(ETAS)).run()  # the file's duration and seed
metrics = tracking_metrics(results, 800, 1599)
for i, eta in enumerate(ETAS):
    print(f"eta = {eta:<5}  E_p = {metrics['Ep'][i]:.8g} rad^2   E_v = {metrics['Ev'][i]:.4g}   "
          f"E_c = {metrics['Ec'][i]:.4g} m^2")
best = int(np.argmin(metrics["Ep"]))
print(f"lowest E_p at eta = {ETAS[best]}")
