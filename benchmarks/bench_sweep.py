"""Sweep throughput and memory: 1,000 configurations of Scheme B in batches against one by one.

The grid is η (20 values, logspace(-2.5, -1)) × seed (10) × payload mass (0, 5, 10, 15, 20 kg)
on the circle, 1600 samples each (8 s at T = 5 ms), metrics only (no history kept). It runs
the whole grid batched (chunks of --chunk rows) with the compiled engine (numpy where it cannot
be had) on the sweep's default threads (one per usable CPU, see blocks.sweep.execute), then
again with the numpy engine (its default: one thread), then a sample of the same configurations
one by one (batch 1, the compiled engine, one after the other as a user's loop runs them), from
which the one-by-one time of all of them is estimated. ``speedup`` is one by one / batched in
wall time (the issue's figure); ``speedup_cpu`` is the same in CPU seconds, what it is per core.
Goals (issue 8): >= 10x over one by one; <= 3 us per configuration and sample (>= 7x below the
numpy batch of about 21.5 us); peak memory <= 500 MB.

Usage: python benchmarks/bench_sweep.py [--json PATH] [--sample N] [--chunk N] [--duration S]
                                        [--threads N]
"""
from __future__ import annotations

import os

# one BLAS thread: on a shared 2-core machine OpenBLAS's threads make numpy's small batched
# products several times slower, for both the batched and the one-by-one runs
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import json
import resource
import time
from pathlib import Path

import numpy as np

from blocks.sweep import make_plan, run_plan
from blocks.sweep.axes import parse_grid_option

DIAGRAM = Path(__file__).resolve().parents[1] / "diagrams" / "scheme_b.yaml"
GRID = ["nn.eta=logspace(-2.5,-1,20)", "seed=0:10", "plant.payload_mass=0,5,10,15,20"]


def peak_mb() -> float:
    """Peak resident memory of this process so far, MB (Linux reports kB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def compiled_available() -> bool:
    """True if the compiled engine can be had here (a C compiler, the built library)."""
    from blocks.jung_hsia.compiled.engine import compiled_library

    try:
        return compiled_library() is not None
    except Exception:  # no compiler: the bench then measures numpy against itself
        return False


def timed(grid, overrides, chunk, engine, threads=None):
    """(wall s, table) of the whole grid on ``threads`` (None: the sweep's default); the CPU
    seconds of the last call (all its threads) in ``timed.cpu``, its threads in ``timed.threads``."""
    plan = make_plan(DIAGRAM, grid=grid, overrides=overrides, chunk_size=chunk, engine=engine)
    t0, c0 = time.perf_counter(), time.process_time()
    result = run_plan(plan, None, progress=False, threads=threads)
    timed.cpu, timed.threads = time.process_time() - c0, result.threads
    return time.perf_counter() - t0, result.table


def max_rel_diff(values, reference) -> float:
    """Largest |values − reference| / |reference| (0 for no values)."""
    values, reference = np.asarray(values, float), np.asarray(reference, float)
    return float(np.max(np.abs(values - reference) / np.abs(reference), initial=0.0))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write the figures to this JSON file")
    ap.add_argument("--sample", type=int, default=8, help="configurations timed one by one (default 8)")
    ap.add_argument("--chunk", type=int, default=250, help="configurations per batch (default 250)")
    ap.add_argument("--duration", type=float, default=8.0, help="s per run (default 8, the paper's)")
    ap.add_argument("--threads", type=int, help="threads of the batched compiled run (default: the sweep's)")
    args = ap.parse_args(argv)

    overrides = [f"duration={args.duration}"]
    grid = [parse_grid_option(g) for g in GRID]
    plan = make_plan(DIAGRAM, grid=grid, overrides=overrides, chunk_size=args.chunk)
    configs, samples = len(plan.configs), int(round(args.duration / plan.spec.T))
    engine = "compiled" if compiled_available() else "numpy"

    batched_s, table = timed(grid, overrides, args.chunk, engine, args.threads)
    batched_cpu, threads = timed.cpu, timed.threads
    memory = peak_mb()  # the batched sweep comes first: this peak is the sweep's (plus imports)
    numpy_s, numpy_table = (timed(grid, overrides, args.chunk, "numpy") if engine != "numpy"
                            else (batched_s, table))
    ok = np.isnan(table["diverged_at"]) & np.isnan(numpy_table["diverged_at"])
    np.testing.assert_allclose(table["Ep"][ok], numpy_table["Ep"][ok], rtol=1e-6)
    engines_diff = max_rel_diff(table["Ep"][ok], numpy_table["Ep"][ok])

    # one by one: a spread-out sample of the same configurations, each a batch of one
    picks = np.linspace(0, configs - 1, args.sample).round().astype(int)
    one_s, one_cpu, one_diffs = [], [], []
    for i in picks:
        names, values = plan.names, plan.configs[i]
        seconds, row = timed([parse_grid_option(f"{n}={v}") for n, v in zip(names, values)],
                             overrides, 1, engine)
        one_s.append(seconds)
        one_cpu.append(timed.cpu)
        if np.isnan(row["diverged_at"][0]) and np.isnan(table["diverged_at"][i]):
            np.testing.assert_allclose(row["Ep"][0], table["Ep"][i], rtol=1e-6)
            one_diffs.append(max_rel_diff(row["Ep"][0], table["Ep"][i]))
    one_by_one = float(np.mean(one_s)) * configs
    one_by_one_cpu = float(np.mean(one_cpu)) * configs

    out = {"configs": configs, "samples": samples, "chunk": args.chunk, "engine": engine,
           "batched_s": round(batched_s, 3), "one_by_one_s_estimated": round(one_by_one, 1),
           "one_by_one_sampled": len(picks), "speedup": round(one_by_one / batched_s, 2),
           "us_per_config_sample": round(batched_s / (configs * samples) * 1e6, 3),
           "numpy_us_per_config_sample": round(numpy_s / (configs * samples) * 1e6, 3),
           "peak_mb": round(memory, 1), "diverged": int(np.sum(~np.isnan(table["diverged_at"]))),
           # the machine may be shared: CPU time of the batched run (all its threads), for
           # comparison with wall time
           "batched_cpu_s": round(batched_cpu, 3),
           "numpy_over_batched": round(numpy_s / batched_s, 2),
           "threads": threads, "one_by_one_cpu_s_estimated": round(one_by_one_cpu, 1),
           "speedup_cpu": round(one_by_one_cpu / batched_cpu, 2),
           # the same numbers, or the comparisons mean nothing: E_p of the rows that ran to
           # the end, numpy batch and one by one against the batched run
           "numpy_diverged": int(np.sum(~np.isnan(numpy_table["diverged_at"]))),
           "engines_rows_compared": int(ok.sum()), "engines_max_rel_diff_Ep": engines_diff,
           "one_by_one_rows_compared": len(one_diffs),
           "one_by_one_max_rel_diff_Ep": max(one_diffs, default=0.0)}
    print(f"Scheme B sweep: {configs} configurations x {samples} samples, batches of {args.chunk}, "
          f"metrics only ({out['diverged']} diverged)")
    print(f"{'':34s} {'seconds':>9s} {'us/config/sample':>17s}")
    print(f"{f'batched, {engine}, {threads} thread(s)':34s} {batched_s:9.2f} "
          f"{out['us_per_config_sample']:17.3f}   (CPU {batched_cpu:.1f} s)")
    print(f"{'batched, numpy':34s} {numpy_s:9.2f} {out['numpy_us_per_config_sample']:17.3f}")
    print(f"{f'one by one, {engine} (est. from {len(picks)})':34s} {one_by_one:9.1f} "
          f"{one_by_one / (configs * samples) * 1e6:17.3f}   (CPU {one_by_one_cpu:.1f} s)")
    print(f"speedup one by one / batched: {out['speedup']:.1f}x wall (goal >= 10x), "
          f"{out['speedup_cpu']:.1f}x CPU; peak memory {out['peak_mb']:.0f} MB (goal <= 500 MB)")
    print(f"{engine} batch / numpy batch: {out['numpy_over_batched']:.1f}x faster per configuration "
          f"and sample (goal >= 7x); {out['us_per_config_sample']:.2f} us (goal <= 3 us)")
    print(f"same E_p: numpy batch within {engines_diff:.2g} (relative, {int(ok.sum())} rows), "
          f"one by one within {out['one_by_one_max_rel_diff_Ep']:.2g} ({len(one_diffs)} rows)")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
    return out


if __name__ == "__main__":
    main()
