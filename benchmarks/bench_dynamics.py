"""Time the robot dynamics: python benchmarks/bench_dynamics.py

Prints microseconds per call for the functions the plant and the computed-torque law call
every tick, at batch 1 and batch 10, and for the reference recursive Newton-Euler.  The
targets (from the design brief) are forward_dynamics <= 40 us at batch 1 and <= 150 us at
batch 10: the plant makes 20 such calls per 5 ms tick (RK4 x 5 substeps).
"""

from __future__ import annotations

import pathlib
import sys
import timeit

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "src"))

from blocks.jung_hsia.robot import (  # noqa: E402
    coriolis,
    dynamics_terms,
    forward_dynamics,
    gravity,
    inertia,
    inverse_dynamics,
    puma560_true,
    rne,
)


def per_call_us(fn, min_time=0.3) -> float:
    """Best of 5 repeats, each long enough to last about min_time / 5 seconds."""
    timer = timeit.Timer(fn)
    number, _ = timer.autorange()
    number = max(1, int(number * min_time / 5 / 0.2))
    return min(timer.repeat(repeat=5, number=number)) / number * 1e6


def _cases(model, batch, q, qd, t):
    return [
        (f"forward_dynamics           batch {batch:>5}", lambda: forward_dynamics(model, q, qd, t)),
        (f"inverse_dynamics           batch {batch:>5}", lambda: inverse_dynamics(model, q, qd, t)),
        (f"dynamics_terms (D, Cq', G) batch {batch:>5}", lambda: dynamics_terms(model, q, qd)),
        (
            f"inertia+coriolis+gravity   batch {batch:>5}",
            lambda: (inertia(model, q), coriolis(model, q, qd), gravity(model, q)),
        ),
    ]


def main() -> None:
    model = puma560_true()
    rng = np.random.default_rng(0)
    rows = []
    for label, shape in (("1", (3,)), ("(1,3)", (1, 3)), ("10", (10, 3))):
        q = rng.uniform(-np.pi, np.pi, shape)
        qd, tau = rng.normal(size=shape), rng.normal(size=shape) * 10
        rows += _cases(model, label, q, qd, tau)
    q, qd, qdd = rng.normal(size=(3, 3))
    rows.append(("rne (reference)            batch     1", lambda: rne(model, q, qd, qdd)))

    print(f"numpy {np.__version__}, python {sys.version.split()[0]}")
    timings = {}
    for name, fn in rows:
        timings[name] = per_call_us(fn)
        print(f"{name}: {timings[name]:8.1f} us/call")
    fd1 = timings[rows[0][0]]  # forward_dynamics at batch 1
    print(f"plant cost of 40 000 ticks x 20 forward_dynamics calls at batch 1: {fd1 * 0.8:.1f} s")


if __name__ == "__main__":
    main()
