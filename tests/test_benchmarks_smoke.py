"""Smoke tests of the benchmark scripts bench_paper, bench_sweep and bench_scheduler: each runs
on a tiny size and writes a complete, self-consistent JSON (every figure there, the ratios the
quotients of the figures they are made of), and the agreement each measures between the runs it
times is what the code achieves.

No time is asserted: speed targets are for the benchmarks' own output on a full-size run, with
ratios against a baseline measured in the same run, not for unit tests on a shared machine.
bench_hybrid runs here too. bench_dynamics (no JSON, no size) and bench_fmu's plant part (no
size; it builds two FMUs) are not run here; its closed-loop part runs small.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from blocks.sweep.execute import available_cpus

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def run_bench(name: str, tmp_path: Path, *args: str) -> dict:
    out = tmp_path / f"{name}.json"
    proc = subprocess.run([sys.executable, str(BENCHMARKS / f"{name}.py"), "--json", str(out), *args],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip(), "a benchmark prints its table"
    return json.loads(out.read_text())


def positive(*values) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in values)


@pytest.mark.study  # benchmarks/bench_paper.py times scheme_b
def test_bench_paper_runs_small_with_both_engines_in_agreement(tmp_path):
    out = run_bench("bench_paper", tmp_path, "--repeat", "1", "--steps", "200")
    assert set(out) == {"compiled_us_per_sample", "numpy_us_per_sample", "speedup",
                        "compiled_realtime_factor", "numpy_realtime_factor",
                        "compiled_cpu_us_per_sample", "numpy_cpu_us_per_sample", "samples",
                        "goal_us_per_sample", "engines_max_scaled_diff"}
    assert positive(out["compiled_us_per_sample"], out["numpy_us_per_sample"], out["speedup"],
                    out["compiled_cpu_us_per_sample"], out["numpy_cpu_us_per_sample"])
    assert (out["samples"], out["goal_us_per_sample"]) == (200, 33.0)
    assert out["speedup"] == pytest.approx(out["numpy_us_per_sample"] / out["compiled_us_per_sample"],
                                           rel=0.01)
    for engine in ("compiled", "numpy"):  # T = 5 ms over the time per sample
        assert out[f"{engine}_realtime_factor"] == pytest.approx(5000.0 / out[f"{engine}_us_per_sample"],
                                                                 rel=0.01)
    # the compiled and numpy runs give the same numbers: 2.2e-15 of a signal's scale measured
    # over these 200 samples (the script itself refuses more than 1e-12)
    assert 0.0 <= out["engines_max_scaled_diff"] < 1e-13


@pytest.mark.study  # benchmarks/bench_sweep.py times scheme_b
def test_bench_sweep_runs_small_with_batched_numpy_and_lone_runs_in_agreement(tmp_path):
    out = run_bench("bench_sweep", tmp_path, "--duration", "0.05", "--sample", "2", "--chunk", "500")
    assert set(out) == {"configs", "samples", "chunk", "engine", "batched_s", "one_by_one_s_estimated",
                        "one_by_one_sampled", "speedup", "us_per_config_sample",
                        "numpy_us_per_config_sample", "peak_mb", "diverged", "batched_cpu_s",
                        "numpy_over_batched", "threads", "one_by_one_cpu_s_estimated", "speedup_cpu",
                        "numpy_diverged", "engines_rows_compared", "engines_max_rel_diff_Ep",
                        "one_by_one_rows_compared", "one_by_one_max_rel_diff_Ep"}
    assert (out["configs"], out["samples"], out["chunk"], out["one_by_one_sampled"]) == (1000, 10, 500, 2)
    assert positive(out["batched_s"], out["one_by_one_s_estimated"], out["us_per_config_sample"],
                    out["numpy_us_per_config_sample"], out["peak_mb"], out["batched_cpu_s"],
                    out["one_by_one_cpu_s_estimated"])
    assert out["speedup"] == pytest.approx(out["one_by_one_s_estimated"] / out["batched_s"], rel=0.02)
    assert out["speedup_cpu"] == pytest.approx(out["one_by_one_cpu_s_estimated"] / out["batched_cpu_s"],
                                               rel=0.05)
    assert out["numpy_over_batched"] == pytest.approx(
        out["numpy_us_per_config_sample"] / out["us_per_config_sample"], rel=0.02)
    assert out["us_per_config_sample"] == pytest.approx(out["batched_s"] / (1000 * 10) * 1e6, rel=0.01)
    # 2 chunks of 500: the sweep's default threads
    assert out["threads"] == (min(2, available_cpus()) if out["engine"] == "compiled" else 1)
    # nothing diverges in 10 samples, so every row is compared: E_p of the numpy batch within
    # 2.0e-13 (relative) of the batched run's, measured; the lone runs are on the batched run's
    # engine, and the compiled engine's rows in lockstep are bit for bit those of a lone run
    # (tests/codegen/test_nn_lanes.py), numpy's to round-off
    assert (out["diverged"], out["numpy_diverged"]) == (0, 0)
    assert (out["engines_rows_compared"], out["one_by_one_rows_compared"]) == (1000, 2)
    assert 0.0 <= out["engines_max_rel_diff_Ep"] < 1e-11
    if out["engine"] == "compiled":
        assert out["one_by_one_max_rel_diff_Ep"] == 0.0
    else:
        assert 0.0 <= out["one_by_one_max_rel_diff_Ep"] < 1e-11


def test_bench_scheduler_runs_small_with_the_numpy_loop_in_agreement(tmp_path):
    out = run_bench("bench_scheduler", tmp_path, "--repeat", "1", "--no-peers")
    assert set(out) == {"blocks_us_per_step", "numpy_us_per_step", "ratio", "steps", "goal_ratio",
                        "repeat", "blocks_median_us_per_step", "numpy_median_us_per_step",
                        "cpu_ratio", "max_abs_diff_vs_numpy_loop"}
    assert positive(out["blocks_us_per_step"], out["numpy_us_per_step"], out["ratio"], out["cpu_ratio"])
    assert (out["steps"], out["goal_ratio"], out["repeat"]) == (3200, 1.25, 1)
    assert out["ratio"] == pytest.approx(out["blocks_us_per_step"] / out["numpy_us_per_step"], rel=0.01)
    # of one run, the best is the median
    assert (out["blocks_median_us_per_step"], out["numpy_median_us_per_step"]) == (
        out["blocks_us_per_step"], out["numpy_us_per_step"])
    # the scheduler and the hand-written loop give the same numbers: 3.1e-16 measured (outputs
    # of order 1; the script itself refuses more than 1e-12)
    assert 0.0 <= out["max_abs_diff_vs_numpy_loop"] < 1e-14


def test_bench_hybrid_runs_small_with_its_runs_in_agreement(tmp_path):
    out = run_bench("bench_hybrid", tmp_path, "--repeat", "1", "--duration", "5", "--rows", "20",
                    "--lone-sample", "3")
    for key in ("blocks_s", "python_control_s", "solve_ivp_s", "rk4_batch_s", "rk4_one_by_one_s"):
        assert positive(out[key]), key
    assert out["speedup_vs_python_control"] == pytest.approx(
        out["python_control_s"] / out["blocks_s"], rel=1e-9)
    assert out["ratio_vs_solve_ivp"] == pytest.approx(out["blocks_s"] / out["solve_ivp_s"], rel=1e-9)
    assert out["rk4_batch_speedup"] == pytest.approx(out["rk4_one_by_one_s"] / out["rk4_batch_s"],
                                                     rel=1e-9)
    # the same loop at the same tolerances: the runs agree far below the signals' scale (~1)
    assert out["max_abs_diff_vs_python_control"] < 1e-6
    assert out["max_abs_diff_vs_solve_ivp"] < 1e-6
    assert out["rk4_batch_vs_lone_max_abs_diff"] < 1e-12
    # the compiled engine's rk4 batch: the native loop, the Python engine's numbers (1e-12,
    # tests/codegen/test_hybrid_rk4.py), its ratio the quotient of the two timings
    assert positive(out["rk4_compiled_batch_s"]) and out["rk4_compiled_tick_loop"] == "native"
    assert out["rk4_compiled_speedup"] == pytest.approx(
        out["rk4_batch_s"] / out["rk4_compiled_batch_s"], rel=1e-9)
    assert out["rk4_compiled_vs_python_max_abs_diff"] < 1e-12


@pytest.mark.study  # benchmarks/bench_fmu.py's closed loop is scheme_b
def test_bench_fmu_closed_loop_runs_small_and_the_program_agrees_with_the_engine(tmp_path):
    out = run_bench("bench_fmu", tmp_path, "--part", "closed-loop", "--steps", "50", "--repeat", "1")
    loop = out["closed_loop"]
    figures = loop["us_per_sample"]
    assert set(figures) == {"compiled engine", "C program alone", "FMU doStep from C",
                            "FMU doStep from fmpy"}
    assert positive(*figures.values()) and loop["samples"] == 50
    for name, us in figures.items():
        assert loop["ratio_to_engine"][name] == pytest.approx(us / figures["compiled engine"], rel=1e-9)
    assert loop["goals"] == {"C program alone": 1.2, "FMU doStep from C": 1.5}
    assert loop["program_minus_engine_q"] == 0.0  # the same kernels on the same arena
