"""Scheduler overhead: blocks vs a hand-written numpy loop on the same closed loop.

Plant: three double integrators (6 states), c2d (ZOH) at T = 5 ms; state feedback u = K(r - x)
with K from control.dlqr; constant reference; 3200 steps; both record the plant output and the
control. Usage: python benchmarks/bench_scheduler.py [--json PATH] [--repeat N]
"""
from __future__ import annotations

import argparse
import json
import time

import control
import numpy as np

from blocks import DiagramBuilder, Simulator
from blocks.library import Constant, Gain, LTISystem, Sum

T, STEPS = 0.005, 3200


def plant_and_gain():
    A = np.kron(np.eye(3), [[0.0, 1.0], [0.0, 0.0]])
    B = np.kron(np.eye(3), [[0.0], [1.0]])
    sysd = control.c2d(control.ss(A, B, np.eye(6), np.zeros((6, 3))), T)
    K, _, _ = control.dlqr(sysd, np.eye(6), np.eye(3))
    return sysd, K


def blocks_simulator(sysd, K, r):
    b = DiagramBuilder(T, name="bench")
    b.add("ref", Constant(value=r))
    b.add("err", Sum(signs="+-"))
    b.add("K", Gain(K=K))
    b.add("plant", LTISystem(sys=sysd))
    for src, dst in [("ref.y", "err.u1"), ("plant.y", "err.u2"), ("err.y", "K.u"), ("K.y", "plant.u")]:
        b.connect(src, dst)
    b.record("plant.y", "K.y")
    return Simulator(b.build())


def numpy_loop(sysd, K, r, steps):
    """What one would write by hand for full-state feedback (y = x, so no C product):
    preallocated records, 1-D arrays, ndarray.dot (about twice as fast as @ on tiny arrays)."""
    A, B = sysd.A, sysd.B
    x = np.zeros(6)
    ys = np.empty((steps, 6))
    us = np.empty((steps, 3))
    for k in range(steps):
        u = K.dot(r - x)
        ys[k] = x
        us[k] = u
        x = A.dot(x) + B.dot(u)
    return ys, us


def best_of(fn, repeat):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best / STEPS * 1e6


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write the numbers to this JSON file")
    ap.add_argument("--repeat", type=int, default=7, help="best of N runs (default 7)")
    args = ap.parse_args(argv)

    sysd, K = plant_and_gain()
    r = np.array([1.0, 0.0, -0.5, 0.0, 0.25, 0.0])
    sim = blocks_simulator(sysd, K, r)
    res = sim.run(steps=STEPS)
    ys, us = numpy_loop(sysd, K, r, STEPS)
    # same numbers, or the comparison means nothing
    np.testing.assert_allclose(res.row("plant.y"), ys, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.row("K.y"), us, rtol=0, atol=1e-12)

    def run_blocks():
        sim.reset()
        sim.run(steps=STEPS)

    blocks_us = best_of(run_blocks, args.repeat)
    numpy_us = best_of(lambda: numpy_loop(sysd, K, r, STEPS), args.repeat)
    out = {"blocks_us_per_step": round(blocks_us, 3), "numpy_us_per_step": round(numpy_us, 3),
           "ratio": round(blocks_us / numpy_us, 3), "steps": STEPS, "goal_ratio": 1.5}
    print(f"blocks scheduler: {blocks_us:7.2f} us/step")
    print(f"numpy loop:       {numpy_us:7.2f} us/step")
    print(f"ratio:            {out['ratio']:7.2f}  (goal <= 1.5)")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
    return out


if __name__ == "__main__":
    main()
