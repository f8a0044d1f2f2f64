"""A sampled-data loop checked against the exact zero-order-hold solution.

A continuous plant is integrated between ticks under a discrete controller.

The diagram (diagrams/sampled_data.yaml) is python-control's sampled-data example: the plant
0.5/(0.1 s + 1) with ``method: continuous`` under the controller 1/(z − 0.9) at 0.1 s, on a
base tick of 0.02 s. Between two controller samples its output is held, so the plant's exact
samples are those of its ZOH discretisation at 0.02 s; the run equals them to the solver's
tolerance.

    python examples/sampled_data.py
"""
from pathlib import Path

import control
import numpy as np

from blocks import Simulator, load_diagram

DIAGRAM = Path(__file__).resolve().parents[1] / "diagrams" / "sampled_data.yaml"


def exact_zoh(steps: int, T: float = 0.02, every: int = 5) -> np.ndarray:
    """The plant's output at t = k T, k < steps, from the loop run with the plant's exact ZOH
    discretisation (python-control's c2d) and the controller at every-th tick."""
    plant = control.c2d(control.ss(control.tf([0.5], [0.1, 1.0])), T, method="zoh")
    ctrl = control.ss(control.tf([1.0], [1.0, -0.9], True))
    xp, xc, u = np.zeros(plant.nstates), np.zeros(ctrl.nstates), 0.0
    y = np.empty(steps)
    for k in range(steps):
        y[k] = (plant.C @ xp).item()
        if k % every == 0:
            u = (ctrl.C @ xc).item()
            xc = ctrl.A @ xc + ctrl.B[:, 0] * (1.0 - y[k])
        xp = plant.A @ xp + plant.B[:, 0] * u
    return y


def main() -> float:
    res = Simulator(load_diagram(DIAGRAM)).run()
    y = res.row("plant.y")[:, 0]
    diff = float(np.abs(y - exact_zoh(len(y))).max())
    print(f"plant output at {len(y)} ticks: max |run - exact ZOH| = {diff:.2e} "
          f"(solver {res.meta['solver']['method']}, rtol {res.meta['solver']['rtol']:g})")
    print(f"y(4 s) = {y[-1]:.6f}")
    return diff


if __name__ == "__main__":
    main()
