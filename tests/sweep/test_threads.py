"""Sweeps on threads of this process: the one-thread table and files in any finishing order,
writes from the main thread, the default thread count, stopping running chunks."""
import dataclasses
import json
import os
import threading
from pathlib import Path

import numpy as np
import pytest

import blocks
from blocks.cli import main
from blocks.core import DiagramError, RunStopped
from blocks.sweep import execute, make_plan, run_plan, tasks_of
from blocks.sweep.axes import parse_grid_option
from blocks.sweep.store import Store

REPO = Path(__file__).resolve().parents[2]
LOOP = str(REPO / "tests" / "diagrams" / "first_order_loop.yaml")
GRID = ["k.K=5.0,300.0,2.0", "seed=0:2"]  # k = 300 /s diverges at tick 7


def plan(chunk=1, engine="numpy", duration=0.5, grid=GRID):
    return make_plan(LOOP, grid=[parse_grid_option(g) for g in grid], overrides=[f"duration={duration}"],
                     chunk_size=chunk, engine=engine)


def assert_same_table(a, b):
    assert a.dtype == b.dtype
    for name in a.dtype.names:
        np.testing.assert_array_equal(a[name], b[name])


@pytest.mark.parametrize("engine", ["numpy", "compiled"])
def test_threads_give_the_one_thread_table_and_files_in_any_finishing_order(tmp_path, monkeypatch, engine):
    real_run, real_save = execute.run_chunk, Store.save
    ran_on, saved = set(), []
    # on threads: chunks 0, 1 and 2 meet (so three threads hold one each), and chunk 0 ends
    # only once chunk 1 is saved (so the files come out of order); the waits' 60 s are
    # against a hang only
    three_met, second_saved, on_threads = threading.Barrier(3, timeout=60), threading.Event(), []

    def first_after_second(task, stop=None):
        ran_on.add(threading.current_thread().name)
        if on_threads and task.index < 3:
            three_met.wait()
        if on_threads and task.index == 0:
            assert second_saved.wait(60), "chunk 1 was never saved"
        return real_run(task, stop)

    def save(store, outcome):
        saved.append((outcome.index, threading.current_thread() is threading.main_thread()))
        real_save(store, outcome)
        if on_threads and outcome.index == 1:
            second_saved.set()

    monkeypatch.setattr(execute, "run_chunk", first_after_second)
    monkeypatch.setattr(Store, "save", save)
    one = run_plan(plan(engine=engine), tmp_path / "one", threads=1)
    assert one.threads == 1 and [i for i, _ in saved] == list(range(6))
    saved.clear(), ran_on.clear(), on_threads.append(True)
    three = run_plan(plan(engine=engine), tmp_path / "three", threads=3)
    assert three.threads == 3 and three.ran == 6
    order = [i for i, _ in saved]
    assert sorted(order) == list(range(6)) and order.index(1) < order.index(0)
    assert all(main for _, main in saved), "every chunk file is written by the main thread"
    assert len(ran_on) == 3 and threading.main_thread().name not in ran_on

    assert_same_table(three.table, one.table)
    assert three.messages == one.messages and any(three.messages)
    for name in ("summary.csv", "summary.md", "manifest.json"):
        assert (tmp_path / "three" / name).read_bytes() == (tmp_path / "one" / name).read_bytes(), name
    files = sorted(p.name for p in (tmp_path / "one" / "chunks").iterdir())
    assert files == sorted(p.name for p in (tmp_path / "three" / "chunks").iterdir()) and len(files) == 6
    for name in files:
        with np.load(tmp_path / "one" / "chunks" / name) as a, np.load(tmp_path / "three" / "chunks" / name) as b:
            assert a.files == b.files
            for key in a.files:
                if key != "meta":  # its run time differs
                    np.testing.assert_array_equal(a[key], b[key])
            assert json.loads(str(a["meta"]))["key"] == json.loads(str(b["meta"]))["key"]


def test_the_progress_bar_counts_configurations_as_chunks_finish(monkeypatch):
    seen = []

    class Recorder:
        def __init__(self, total, label, **kwargs):
            seen.append(("total", total))

        def update(self, done):
            seen.append(done)

        def close(self):
            seen.append("closed")

    monkeypatch.setattr(blocks.sweep, "Progress", Recorder)
    run_plan(plan(chunk=2), None, threads=2)
    assert seen == [("total", 6), 0, 2, 4, 6, "closed"]


def test_default_threads_are_the_usable_cpus_on_the_compiled_engine_and_one_on_numpy(monkeypatch):
    from blocks.core import engines

    # default_threads asks whether the compiled engine can run here: whether this machine can
    # build its C is not what is tested, so it can, and then it cannot (the chunks use numpy)
    compiled = engines._ENGINES["compiled"]
    monkeypatch.setitem(engines._ENGINES, "compiled", dataclasses.replace(
        compiled, unavailable=lambda: "no C compiler"))
    assert execute.default_threads("compiled", 1000) == 1
    assert execute.default_threads("auto", 1000) == 1
    monkeypatch.setitem(engines._ENGINES, "compiled", dataclasses.replace(
        compiled, unavailable=lambda: None))
    cpus = execute.available_cpus()
    assert cpus >= 1
    assert execute.default_threads("compiled", 1) == 1
    assert execute.default_threads("compiled", 1000) == cpus
    assert execute.default_threads("auto", 1000) == cpus
    assert execute.default_threads("numpy", 1000) == 1
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1, 2, 5, 7}, raising=False)
    assert execute.available_cpus() == 5
    assert (execute.default_threads("compiled", 3), execute.default_threads("compiled", 9)) == (3, 5)
    monkeypatch.delattr(os, "sched_getaffinity")
    monkeypatch.setattr(os, "cpu_count", lambda: 3)
    assert execute.available_cpus() == 3
    assert execute.default_threads("numpy", 9) == 1


def test_run_plan_uses_the_default_threads_never_more_than_the_unfinished_chunks(tmp_path, monkeypatch):
    asked = []

    def eight_on_compiled(engine, chunks):  # default_threads without this machine's compiler
        asked.append((engine, chunks))
        return 8 if engine == "compiled" else 1

    monkeypatch.setattr(blocks.sweep, "default_threads", eight_on_compiled)
    p = plan(chunk=2, engine="compiled")  # 3 chunks
    first = run_plan(p, tmp_path / "s")
    assert (first.threads, first.ran) == (3, 3)
    next(iter((tmp_path / "s" / "chunks").iterdir())).unlink()
    again = run_plan(p, tmp_path / "s")
    assert (again.threads, again.ran, again.reused) == (1, 1, 2)
    assert (run_plan(p, tmp_path / "s").threads, run_plan(plan(chunk=2), None).threads) == (0, 1)
    assert asked == [("compiled", 3), ("compiled", 1), ("numpy", 3)]  # not asked with none to run


def test_threads_are_a_positive_integer_and_not_given_with_dask(tmp_path, capsys):
    for bad in (0, -1, True, 1.5):
        with pytest.raises(DiagramError, match="threads must be a positive integer"):
            run_plan(plan(), None, threads=bad)
    with pytest.raises(DiagramError, match="not both"):
        run_plan(plan(), None, threads=2, workers=1)
    args = ["sweep", LOOP, "--grid", "k.K=5.0", "--set", "duration=0.1", "--out", str(tmp_path / "s")]
    assert main(args + ["--threads", "0"]) == 2
    assert "--threads must be a positive integer, got 0" in capsys.readouterr().err
    assert main(args + ["--threads", "2", "--scheduler", "tcp://localhost:1"]) == 2
    err = capsys.readouterr().err
    assert "--threads" in err and "--scheduler/--workers" in err and "not both" in err
    assert not (tmp_path / "s").exists()
    assert main(args + ["--threads", "2"]) == 0


@pytest.mark.parametrize("engine", ["numpy", "compiled"])
def test_a_stop_event_ends_a_run_and_an_unset_one_changes_no_number(engine):
    for path, batch in (("diagrams/example_lqr.yaml", 1), (LOOP, 3)):  # speculating; the tick runner, limits
        diagram = blocks.load_diagram(REPO / path, ["duration=1.0"])
        plain = blocks.Simulator(diagram, batch=batch, engine=engine).run()
        stop = threading.Event()
        watched = blocks.Simulator(diagram, batch=batch, engine=engine).run(stop=stop)
        assert plain.signals.keys() == watched.signals.keys()
        for name in plain.signals:
            np.testing.assert_array_equal(plain[name], watched[name])
        stop.set()
        sim = blocks.Simulator(diagram, batch=batch, engine=engine)
        with pytest.raises(RunStopped, match="stopped at t = 0 s"):
            sim.run(stop=stop)
        assert (sim.k, sim.status) == (0, "interrupted")


def test_an_interrupt_stops_running_chunks_and_runs_no_more(monkeypatch):
    """Ctrl-C in the main thread as the first chunk comes in, with chunk 1 running on the other
    thread: chunk 1 is stopped, not run to its end, and no other chunk runs a tick. Chunk 0
    starts once chunk 1 has (so chunk 1 is under way, not still waiting for a thread); chunks
    2 and 3, should a thread take one up before the sweep drops them, begin only once it is
    stopping. How soon a stop ends a run, in ticks, is
    test_a_stop_set_during_a_run_ends_it_within_its_check."""
    p = plan(chunk=10, engine="compiled", duration=60.0, grid=["k.K=logspace(-2.5,-1.5,10)", "seed=0:4"])
    tasks = tasks_of(p, p.chunks)  # 4 chunks of 10 rows, 6,000 ticks each
    tasks[0] = dataclasses.replace(tasks[0], duration=0.1)  # 10 ticks
    # 30,000,000 ticks, some 30 s of CPU: if the stop did not end it, the test would say so
    tasks[1] = dataclasses.replace(tasks[1], duration=300000.0)
    real = execute.run_chunk
    ends, delivered, second_began = {}, [], threading.Event()

    def watched(task, stop=None):
        if task.index == 0 and not second_began.wait(60):  # 60 s: against a hang only
            raise RuntimeError("chunk 1 never began")
        if task.index >= 2 and not stop.wait(60):
            raise RuntimeError("the sweep never stopped")
        if task.index == 1:
            second_began.set()
        try:
            out = real(task, stop)
        except RunStopped as exc:
            ends[task.index] = str(exc)
            raise
        ends[task.index] = "done"
        return out

    def ctrl_c(outcome):  # Ctrl-C in the main thread as the first chunk comes in
        delivered.append(outcome.index)
        if len(delivered) == 1:
            raise KeyboardInterrupt

    monkeypatch.setattr(execute, "run_chunk", watched)
    with pytest.raises(KeyboardInterrupt):
        execute.run_in_process(tasks, ctrl_c, threads=2)
    # the chunk whose on_done Ctrl-C cut short is given to it again, so that it is saved
    assert delivered == [0, 0] and ends.pop(0) == "done"
    stopped_at = float(ends.pop(1).split("stopped at t = ")[1].split()[0])
    assert 0.0 <= stopped_at < 300000.0
    assert all(end.endswith("stopped at t = 0 s") for end in ends.values()), ends


def _stopping_diagram(stop: threading.Event, tick: int) -> blocks.Diagram:
    """A diagram whose one block sets ``stop`` when it computes tick ``tick``."""
    from blocks.core import Block, build
    from blocks.library import Sine

    class SetsStop(Block):
        def setup(self):
            self.add_output("y", 1, depends_on=())

        def outputs(self, t, ctx):
            ctx.y[...] = 0.0
            if round(t / ctx.T) == tick:
                stop.set()

    return build(0.01, {"s": Sine(), "stops": SetsStop()}, [], record=["s.y"])


@pytest.mark.parametrize("batch", [1, 10, 100])
def test_a_stop_set_during_a_run_ends_it_within_its_check(batch):
    """A stop set at tick 1000 of a long run ends it at the next check: within 256 ticks and
    within 8192 row-ticks (Simulator.run's stop), with clock and record in step."""
    from blocks.core.simulator import _STOP_ROW_TICKS

    stop = threading.Event()
    sim = blocks.Simulator(_stopping_diagram(stop, 1000), batch=batch)
    with pytest.raises(RunStopped):
        sim.run(steps=100_000, stop=stop, progress=False)
    every = min(256, _STOP_ROW_TICKS // batch)
    assert 1000 < sim.k <= 1001 + every and len(sim.results()) == sim.k
    assert sim.k % every == 0  # at a check


def test_an_error_of_one_chunk_keeps_its_finished_siblings(monkeypatch):
    """A chunk that fails stops the sweep, but the chunks that had finished meanwhile are still
    handed on (saved), each once, and the error goes up."""
    done, siblings_done = [], threading.Semaphore(0)

    def run(task, stop=None):
        if task.index == 0:  # fails once the others have finished and been handed on
            for _ in range(2):
                assert siblings_done.acquire(timeout=60), "chunks 1 and 2 never came in"  # a hang
            raise RuntimeError("chunk 0 failed")
        return task.index

    def on_done(index):
        done.append(index)
        siblings_done.release()

    monkeypatch.setattr(execute, "run_chunk", run)
    p = plan(chunk=2)  # 3 chunks
    tasks = tasks_of(p, p.chunks)
    with pytest.raises(RuntimeError, match="chunk 0 failed"):
        execute.run_in_process(tasks, on_done, threads=3)
    assert sorted(done) == [1, 2]


def test_a_failing_save_is_not_tried_again_and_the_others_are_kept(monkeypatch):
    monkeypatch.setattr(execute, "run_chunk", lambda task, stop=None: task.index)
    calls = []

    def on_done(index):
        calls.append(index)
        if index == 0:
            raise OSError("disk full")

    p = plan(chunk=2)  # 3 chunks
    tasks = tasks_of(p, p.chunks)
    with pytest.raises(OSError, match="disk full"):
        execute.run_in_process(tasks, on_done, threads=3)
    assert calls.count(0) == 1 and sorted(calls) == [0, 1, 2]


def test_a_second_ctrl_c_abandons_chunks_that_do_not_stop(monkeypatch, capsys):
    """A chunk busy outside the tick loop does not see the stop event: after the Ctrl-C that
    stops the sweep, the next one says what it waits for, and one more stops waiting instead of
    being swallowed. Each Ctrl-C is a real SIGINT raised in the main thread where the test puts
    it, not after a time: the first as the sweep polls its three running chunks, the next two
    as it starts waiting for them to end."""
    import signal
    from concurrent.futures import ThreadPoolExecutor

    began, release, waits = threading.Semaphore(0), threading.Event(), []

    def deaf(task, stop=None):  # ignores stop, as set-up or a stuck user block would
        began.release()
        release.wait(60)  # let go at the end of the test (60 s: against a hang only)
        return task.index

    def ctrl_c_when_all_run(*args, **kwargs):
        for _ in range(3):
            assert began.acquire(timeout=60), "the chunks never began"
        signal.raise_signal(signal.SIGINT)

    class CtrlCWhileWaiting(ThreadPoolExecutor):
        def shutdown(self, wait=True, **kwargs):
            waits.append(wait)
            if wait and len(waits) <= 2:
                signal.raise_signal(signal.SIGINT)
            super().shutdown(wait, **kwargs)

    monkeypatch.setattr(execute, "run_chunk", deaf)
    monkeypatch.setattr(execute, "wait", ctrl_c_when_all_run)
    monkeypatch.setattr(execute, "ThreadPoolExecutor", CtrlCWhileWaiting)
    p = plan(chunk=2)  # 3 chunks, one thread each
    # Python's own handler, as under an interactive shell (a background job starts with
    # SIGINT ignored, and Python then keeps it so)
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            execute.run_in_process(tasks_of(p, p.chunks), lambda outcome: None, threads=3)
        # back while every chunk still runs: abandoned, not waited out
        assert not release.is_set() and waits == [True, True, False]
        err = capsys.readouterr().err
        assert err == ("blocks: waiting for 3 running chunk(s) to stop; Ctrl-C again to abandon "
                       "them\n"), err
    finally:
        signal.signal(signal.SIGINT, before)
        release.set()