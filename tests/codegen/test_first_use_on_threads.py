"""Threads that use the compiled engine for the first time at once (a sweep's chunks on
threads with an empty BLOCKS_CACHE): each library is built and bound once, the fallback
notice is printed once, and every run gets the numbers of a run alone."""
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from blocks.codegen import build, runner
from blocks.codegen.native_kernels import kernel_library
from blocks.core import Simulator
from blocks.io import load_diagram

ROOT = Path(__file__).resolve().parents[2]
DIAGRAMS = ROOT / "diagrams"
LOOP = ROOT / "tests" / "diagrams" / "first_order_loop.yaml"
THREADS = 4


def _on_threads(job):
    """job() on THREADS threads released together; their results."""
    barrier = threading.Barrier(THREADS)

    def run(_):
        barrier.wait()
        return job()

    with ThreadPoolExecutor(THREADS) as pool:
        return list(pool.map(run, range(THREADS)))


def _first_run():
    from blocks.jung_hsia.compiled import engine

    sim = Simulator(load_diagram(DIAGRAMS / "scheme_b.yaml"), batch=2, engine="compiled")
    libs = (engine.compiled_library(), runner.runner_library(), kernel_library())
    return sim.meta["tick_loop"] == "native", libs, sim.run(steps=60, progress=False)


@pytest.mark.study  # with the study's engine: three libraries
def test_threads_starting_together_build_each_library_once(monkeypatch, tmp_path):
    cache = tmp_path / "empty"
    monkeypatch.setenv("BLOCKS_CACHE", str(cache))  # a new cache key: nothing loaded yet
    compiles = []
    real = build.subprocess.run

    def slow_compiler(cmd, **kwargs):  # a wide window for threads to meet in
        out = Path(cmd[cmd.index("-o") + 1]) if "-o" in cmd else None
        if out is not None and cache in out.parents:  # a library's build, not a probe of the compiler
            compiles.append(out.parent.name)
            threading.Event().wait(0.3)
        return real(cmd, **kwargs)

    monkeypatch.setattr(build.subprocess, "run", slow_compiler)
    found = _on_threads(_first_run)
    assert len(compiles) == 3, compiles  # the engine, the runner and the library kernels
    assert sorted(p.name.split("-")[0] for p in cache.glob("*.so")) == [
        "blocks_engine", "blocks_native_kernels", "blocks_runner"]
    assert len(list(cache.iterdir())) == 6  # and the digest of each, nothing else
    assert all(native for native, _, _ in found)
    for _, libs, _ in found[1:]:  # one ctypes handle each, shared
        assert all(a is b for a, b in zip(libs, found[0][1]))
    monkeypatch.undo()
    _, _, alone = _first_run()
    for _, _, results in found:
        for name in alone.names:
            np.testing.assert_array_equal(results[name], alone[name])


def test_threads_without_a_compiler_give_one_notice(monkeypatch, tmp_path, capsys):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setenv("BLOCKS_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(build, "_noticed", set())
    diagram = load_diagram(LOOP)
    sims = _on_threads(lambda: Simulator(diagram, engine="compiled"))
    assert all(s.meta["engine"] == "numpy" and s.meta["tick_loop"] == "python" for s in sims)
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "compiled engine unavailable, using numpy" in err
