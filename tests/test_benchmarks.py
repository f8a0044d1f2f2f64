"""The benchmarks run and write the figures issue 8 names (small sizes; no time is asserted:
speed targets are for the benchmarks' own output, not for tests)."""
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


def test_bench_paper_writes_both_engines_and_their_ratio(tmp_path):
    out = run_bench("bench_paper", tmp_path, "--repeat", "1", "--steps", "200")
    assert positive(out["compiled_us_per_sample"], out["numpy_us_per_sample"], out["speedup"])
    assert out["samples"] == 200
    assert out["speedup"] == pytest.approx(out["numpy_us_per_sample"] / out["compiled_us_per_sample"],
                                           rel=0.01)


def test_bench_sweep_writes_the_issue_keys(tmp_path):
    out = run_bench("bench_sweep", tmp_path, "--duration", "0.05", "--sample", "2", "--chunk", "500")
    for key in ("configs", "batched_s", "one_by_one_s_estimated", "speedup", "us_per_config_sample",
                "numpy_us_per_config_sample", "peak_mb", "batched_cpu_s", "threads",
                "one_by_one_cpu_s_estimated", "speedup_cpu"):
        assert key in out, key
    assert out["configs"] == 1000 and out["samples"] == 10
    assert positive(out["batched_s"], out["one_by_one_s_estimated"], out["us_per_config_sample"],
                    out["numpy_us_per_config_sample"], out["peak_mb"], out["batched_cpu_s"],
                    out["one_by_one_cpu_s_estimated"])
    assert out["speedup"] == pytest.approx(out["one_by_one_s_estimated"] / out["batched_s"], rel=0.02)
    assert out["speedup_cpu"] == pytest.approx(out["one_by_one_cpu_s_estimated"] / out["batched_cpu_s"],
                                               rel=0.05)
    # 2 chunks of 500: the sweep's default threads
    assert out["threads"] == (min(2, available_cpus()) if out["engine"] == "compiled" else 1)


def test_bench_scheduler_keeps_its_keys(tmp_path):
    out = run_bench("bench_scheduler", tmp_path, "--repeat", "1", "--no-peers")
    assert positive(out["blocks_us_per_step"], out["numpy_us_per_step"], out["ratio"])
    assert out["ratio"] == pytest.approx(out["blocks_us_per_step"] / out["numpy_us_per_step"], rel=0.01)
    assert out["goal_ratio"] == 1.25
