"""Hybrid diagrams: blocks' integration of continuous states against python-control and scipy.

1. python-control's MRAC loop (examples/mrac.py: a first-order plant, a reference model and the
   MIT-rule adaptive law as an nlsys, all continuous; r = 1) over --duration s at T = 0.1 s
   with RK45 at rtol 1e-8 (atol 1e-10): blocks (the diagram of the same python-control
   objects) against python-control's ``input_output_response`` of its own interconnect at the
   same tolerances (goal: >= 5x faster) and against a hand-written ``solve_ivp`` of the same
   closed-loop right-hand side with t_eval at the ticks (goal: within 2x of it). The largest
   difference of the plant's state from python-control's is reported.
2. A continuous plant (LTISystem method: continuous, 2 states, driven by a sine) with
   fixed-step rk4 (4 substeps) over --rows batch rows, each its own initial state, on the
   Python engine (numpy's loop integrates) against the same rows one by one (timed on
   --lone-sample rows and scaled to --rows; goal >= 10x), and the same batch on the compiled
   engine (rk4 in C inside the native tick loop) against the Python engine's batch, in the
   same run (``rk4_compiled_speedup``), with their largest difference.

Each figure is the best of --repeat runs. Usage:
    python benchmarks/bench_hybrid.py [--json PATH] [--repeat N] [--duration S] [--rows N]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import control as ct
import numpy as np
from scipy.integrate import solve_ivp

from blocks.core import DiagramBuilder, Simulator
from blocks.library import LTISystem, Sine

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
import mrac  # noqa: E402

T = 0.1
TOLERANCES = {"rtol": 1e-8, "atol": 1e-10}


def best_of(repeat: int, fn):
    """(best wall time in s, the last result) of ``repeat`` calls of fn()."""
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def mrac_rhs(t, z):
    """The MRAC closed loop written out by hand: z = (x, xm, kr, kx), r = 1."""
    x, xm, kr, kx = z
    r = 1.0
    e = x - xm
    return [mrac.A * x + mrac.B * (kr * r - kx * x), mrac.AM * xm + mrac.BM * r,
            -mrac.GAMMA * r * e, mrac.GAMMA * x * e]


def bench_mrac(duration: float, repeat: int) -> dict:
    n = int(round(duration / T))
    t = np.arange(n) * T
    sim = Simulator(mrac.diagram(T, {"method": "RK45", **TOLERANCES}))

    def run_blocks():
        sim.reset()
        return sim.run(steps=n)

    loop = mrac.closed_loop()
    blocks_s, res = best_of(repeat, run_blocks)
    pc_s, ref = best_of(repeat, lambda: ct.input_output_response(
        loop, t, np.ones_like(t), solve_ivp_method="RK45", solve_ivp_kwargs=TOLERANCES))
    ivp_s, sol = best_of(repeat, lambda: solve_ivp(mrac_rhs, (0.0, t[-1]), [0.0] * 4, method="RK45",
                                                    t_eval=t, **TOLERANCES))
    x = res.row("plant.y")[:, 0]
    return {"mrac_duration_s": duration, "blocks_s": blocks_s, "python_control_s": pc_s,
            "solve_ivp_s": ivp_s, "speedup_vs_python_control": pc_s / blocks_s,
            "ratio_vs_solve_ivp": blocks_s / ivp_s,
            "max_abs_diff_vs_python_control": float(np.abs(x - ref.outputs[0]).max()),
            "max_abs_diff_vs_solve_ivp": float(np.abs(x - sol.y[0]).max())}


def rk4_plant(batch: int, x0):
    b = DiagramBuilder(T, solver={"method": "rk4", "substeps": 4}, batch=batch)
    b.add("u", Sine(frequency=0.5))
    b.add("plant", LTISystem(A=[[0.0, 1.0], [-4.0, -0.4]], B=[[0.0], [1.0]], C=[[1.0, 0.0]],
                             method="continuous", x0=x0))
    b.connect("u.y", "plant.u")
    b.record("plant.y")
    return b.build()


def bench_rk4_batch(rows: int, lone_sample: int, repeat: int, steps: int = 100) -> dict:
    x0 = np.random.default_rng(0).standard_normal((rows, 2))
    batched = Simulator(rk4_plant(rows, {"per_row": x0.tolist()}), engine="numpy")
    compiled = Simulator(rk4_plant(rows, {"per_row": x0.tolist()}), engine="compiled")

    def run_batched(sim=batched):
        sim.reset()
        return sim.run(steps=steps)

    batch_s, res = best_of(repeat, run_batched)
    compiled_s, res_c = best_of(repeat, lambda: run_batched(compiled))
    lones = [Simulator(rk4_plant(1, x0[i].tolist()), engine="numpy") for i in range(lone_sample)]

    def run_lones():
        out = []
        for sim in lones:
            sim.reset()
            out.append(sim.run(steps=steps).row("plant.y")[:, 0])
        return out

    lone_s, lone = best_of(repeat, run_lones)
    lone_all_s = lone_s / lone_sample * rows
    diff = max(float(np.abs(res["plant.y"][:, i, 0] - lone[i]).max()) for i in range(lone_sample))
    return {"rk4_rows": rows, "rk4_steps": steps, "rk4_batch_s": batch_s,
            "rk4_one_by_one_s": lone_all_s, "rk4_lone_sample": lone_sample,
            "rk4_batch_speedup": lone_all_s / batch_s, "rk4_batch_vs_lone_max_abs_diff": diff,
            "rk4_compiled_batch_s": compiled_s, "rk4_compiled_tick_loop": res_c.meta["tick_loop"],
            "rk4_compiled_speedup": batch_s / compiled_s,
            "rk4_compiled_vs_python_max_abs_diff": float(np.abs(res_c["plant.y"]
                                                                - res["plant.y"]).max())}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, help="write the figures to this JSON file")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--duration", type=float, default=100.0, help="MRAC run length, s")
    parser.add_argument("--rows", type=int, default=1000, help="rk4 batch rows")
    parser.add_argument("--lone-sample", type=int, default=20,
                        help="rows timed one by one (scaled to --rows)")
    args = parser.parse_args(argv)
    out = {**bench_mrac(args.duration, args.repeat),
           **bench_rk4_batch(args.rows, min(args.lone_sample, args.rows), args.repeat)}
    print(f"MRAC, {args.duration:g} s at T = {T} s, RK45 rtol 1e-8:")
    print(f"  blocks            {out['blocks_s'] * 1e3:9.1f} ms")
    print(f"  python-control    {out['python_control_s'] * 1e3:9.1f} ms   blocks is "
          f"{out['speedup_vs_python_control']:.2f}x faster (goal >= 5x)")
    print(f"  hand solve_ivp    {out['solve_ivp_s'] * 1e3:9.1f} ms   blocks / solve_ivp = "
          f"{out['ratio_vs_solve_ivp']:.2f} (goal <= 2)")
    print(f"  max |blocks - python-control| = {out['max_abs_diff_vs_python_control']:.2e}")
    print(f"rk4 continuous plant, {out['rk4_rows']} rows x {out['rk4_steps']} ticks:")
    print(f"  batched {out['rk4_batch_s'] * 1e3:.1f} ms, one by one {out['rk4_one_by_one_s'] * 1e3:.1f} "
          f"ms (from {out['rk4_lone_sample']} rows): {out['rk4_batch_speedup']:.1f}x (goal >= 10x); "
          f"max |batch - lone| = {out['rk4_batch_vs_lone_max_abs_diff']:.1e}")
    print(f"  compiled batch ({out['rk4_compiled_tick_loop']} loop) "
          f"{out['rk4_compiled_batch_s'] * 1e3:.1f} ms: {out['rk4_compiled_speedup']:.1f}x the "
          f"Python engine's batch; max |compiled - python| = "
          f"{out['rk4_compiled_vs_python_max_abs_diff']:.1e}")
    if args.json:
        args.json.write_text(json.dumps(out, indent=2))
    return out


if __name__ == "__main__":
    main()
