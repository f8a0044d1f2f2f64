"""The paper loop, one configuration: Scheme B on the circle, 1600 samples (8 s at T = 5 ms).

Times the same diagram with the compiled engine and with the numpy engine in the same run
(best of N, the simulator built and the C compiled beforehand), checks that both give the
same numbers, and prints wall microseconds per sample, the real-time factor (T / time per
sample), the speedup numpy / compiled, and the CPU time per sample (steadier than wall time
on a shared machine).  Goal: compiled <= 33 us per sample (>= 150x real time).

Usage: python benchmarks/bench_paper.py [--json PATH] [--repeat N] [--steps N]
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from blocks import Simulator
from blocks.io import load_diagram

DIAGRAM = Path(__file__).resolve().parents[1] / "diagrams" / "scheme_b.yaml"
STEPS = 1600
GOAL_US = 33.0


def timed_engine(engine: str, repeat: int, steps: int = STEPS):
    """(best wall µs per sample, results of the last run, T) of Scheme B on ``engine``; the best
    CPU µs per sample in ``timed_engine.cpu_us`` (the machine may be shared)."""
    sim = Simulator(load_diagram(DIAGRAM), engine=engine)
    if engine == "compiled" and sim.plan.engines.get("plant") != "compiled":
        raise SystemExit("bench_paper: the compiled engine is not available here (see the notice)")
    sim.run(steps=min(steps, 10), progress=False)  # untimed: first-call costs (package versions)
    best, best_cpu, results = float("inf"), float("inf"), None
    for _ in range(repeat):
        sim.reset()
        t0, c0 = time.perf_counter(), time.process_time()
        results = sim.run(steps=steps, progress=False)
        best = min(best, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    timed_engine.cpu_us = best_cpu / steps * 1e6
    return best / steps * 1e6, results, sim.T


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write the figures to this JSON file")
    ap.add_argument("--repeat", type=int, default=5, help="best of N runs per engine (default 5)")
    ap.add_argument("--steps", type=int, default=STEPS,
                    help=f"samples per run (default {STEPS}, the paper's two cycles)")
    args = ap.parse_args(argv)

    compiled_us, compiled, T = timed_engine("compiled", args.repeat, args.steps)
    compiled_cpu = timed_engine.cpu_us
    numpy_us, reference, _ = timed_engine("numpy", max(1, args.repeat // 2), args.steps)
    numpy_cpu = timed_engine.cpu_us
    # same numbers, or the comparison means nothing: each signal's largest difference over
    # its scale (its largest magnitude, at least 1)
    scaled_diff = 0.0
    for name in reference.names:
        scale = max(1.0, np.abs(reference[name]).max())
        np.testing.assert_allclose(compiled[name], reference[name], rtol=0, atol=1e-12 * scale,
                                   err_msg=name)
        scaled_diff = max(scaled_diff, float(np.abs(compiled[name] - reference[name]).max()) / scale)
    out = {"compiled_us_per_sample": round(compiled_us, 3), "numpy_us_per_sample": round(numpy_us, 3),
           "speedup": round(numpy_us / compiled_us, 2),
           "compiled_realtime_factor": round(T * 1e6 / compiled_us, 1),
           "numpy_realtime_factor": round(T * 1e6 / numpy_us, 2),
           "compiled_cpu_us_per_sample": round(compiled_cpu, 3),
           "numpy_cpu_us_per_sample": round(numpy_cpu, 3),
           "samples": args.steps, "goal_us_per_sample": GOAL_US,
           "engines_max_scaled_diff": scaled_diff}
    print(f"Scheme B, circle, {args.steps} samples of {T * 1e3:g} ms, batch 1")
    print(f"{'engine':10s} {'us/sample':>10s} {'x real time':>12s} {'CPU us/sample':>14s}")
    print(f"{'compiled':10s} {compiled_us:10.2f} {out['compiled_realtime_factor']:12.1f} {compiled_cpu:14.2f}")
    print(f"{'numpy':10s} {numpy_us:10.2f} {out['numpy_realtime_factor']:12.2f} {numpy_cpu:14.2f}")
    print(f"speedup {out['speedup']:.1f}x; goal compiled <= {GOAL_US:g} us/sample: "
          f"{'met' if compiled_us <= GOAL_US else 'not met'}")
    print(f"engines agree: largest difference {scaled_diff:.2g} of a signal's scale")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
    return out


if __name__ == "__main__":
    main()
