"""Planning a sweep: axes syntax, configurations, batches and keys (no simulation)."""
import numpy as np
import pytest

from blocks.core import DiagramError
from blocks.core.engines import engine_that_runs
from blocks.sweep import make_plan
from blocks.sweep.axes import parse_grid_option, parse_values, read_list

LOOP = "tests/diagrams/first_order_loop.yaml"  # library blocks only: see the file


def test_axis_syntax():
    eta = parse_values("logspace(-3,-0.5,30)", "x")
    assert len(eta) == 30 and eta[0] == pytest.approx(1e-3) and eta[-1] == pytest.approx(10 ** -0.5)
    np.testing.assert_allclose(np.diff(np.log10(eta)), 2.5 / 29)
    assert parse_values("0:10", "x") == tuple(range(10))          # Python's range: 0..9
    assert parse_values("2:9:3", "x") == (2, 5, 8)
    assert parse_values("0,5,10,20", "x") == (0, 5, 10, 20)
    assert parse_values("[5, 5, 0], [0, 0, 0]", "x") == ([5, 5, 0], [0, 0, 0])
    assert parse_values("linspace(0, 1, 3)", "x") == (0.0, 0.5, 1.0)
    assert parse_grid_option("plant.payload_mass=0,5").name == "plant.payload_mass"
    for bad, match in [("5:5", "empty"), ("logspace(1,2)", "three numbers"), ("[1,", "cannot read")]:
        with pytest.raises(DiagramError, match=match):
            parse_values(bad, "--grid a.b=" + bad)
    with pytest.raises(DiagramError, match="NAME=VALUES"):
        parse_grid_option("nn.eta")


def test_per_row_axes_share_batches_and_others_split_them():
    grid = [parse_grid_option(g) for g in ("y.method=forward,backward", "k.K=0.01,0.02,0.03",
                                           "seed=0:4", "r.value=[1.0, 0.0],[0.0, 1.0]")]
    plan = make_plan(LOOP, grid=grid, chunk_size=10)
    assert len(plan.configs) == 2 * 3 * 4 * 2
    assert plan.per_row == {"y.method": False, "k.K": True, "seed": True, "r.value": True}
    # 24 configurations per integration rule, in batches of at most 10
    assert [len(c.configs) for c in plan.chunks] == [10, 10, 4, 10, 10, 4]
    for c in plan.chunks:
        assert len({cfg[0] for cfg in c.configs}) == 1
        assert [plan.configs[p] for p in c.positions] == c.configs
    assert sorted(p for c in plan.chunks for p in c.positions) == list(range(48))
    spec, rows, seed = plan.chunk_spec(plan.chunks[0])
    assert rows == 10 and seed == [c[2] for c in plan.chunks[0].configs]
    assert spec.blocks["k"].params["K"] == {"per_row": [c[1] for c in plan.chunks[0].configs]}
    assert spec.blocks["y"].params["method"] == "forward"
    # keys: a function of the work; the same plan again has the same keys, other work others
    again = make_plan(LOOP, grid=grid, chunk_size=10)
    assert [c.key for c in again.chunks] == [c.key for c in plan.chunks]
    assert len({c.key for c in plan.chunks}) == len(plan.chunks)
    other = make_plan(LOOP, grid=grid, chunk_size=10, overrides=["y.initial=0.5"])
    assert not {c.key for c in other.chunks} & {c.key for c in plan.chunks}
    assert other.diagram_hash != plan.diagram_hash
    # the engine that runs is in the keys: auto's (the default) is numpy's or compiled's
    keys = {e: {c.key for c in make_plan(LOOP, grid=grid, chunk_size=10, engine=e).chunks}
            for e in ("numpy", "compiled")}
    assert not keys["numpy"] & keys["compiled"] or engine_that_runs("compiled") == "numpy"
    assert {c.key for c in plan.chunks} == keys[engine_that_runs("auto")]


def test_bad_axes_name_the_problem(tmp_path):
    with pytest.raises(DiagramError, match="block 'k', parameter 'KK'"):
        make_plan(LOOP, grid=[parse_grid_option("k.KK=1,2")])
    with pytest.raises(DiagramError, match="unknown block"):
        make_plan(LOOP, grid=[parse_grid_option("nope.K=1,2")])
    with pytest.raises(DiagramError, match="block 'k', parameter 'K': per-row gains must all have one shape"):
        make_plan(LOOP, grid=[parse_grid_option("k.K=0.1,[1.0, 2.0]")])
    with pytest.raises(DiagramError, match="given twice"):
        make_plan(LOOP, grid=[parse_grid_option("seed=0:2"), parse_grid_option("seed=3:5")])
    with pytest.raises(DiagramError, match="nothing to sweep"):
        make_plan(LOOP)


def test_configuration_list_and_sweep_section(tmp_path):
    csv = tmp_path / "configs.csv"
    csv.write_text("k.K,seed,r.value\n0.01,0,\"[5, 5]\"\n0.02,3,\"[1.5, 0]\"\n")
    names, configs = read_list(csv)
    assert names == ["k.K", "seed", "r.value"]
    assert configs == [(0.01, 0, [5, 5]), (0.02, 3, [1.5, 0])]
    plan = make_plan(LOOP, configs_csv=csv)
    assert len(plan.chunks) == 1 and plan.chunk_spec(plan.chunks[0])[0].blocks["r"].params["value"] == \
        {"per_row": [[5, 5], [1.5, 0]]}
    bad = tmp_path / "bad.csv"
    bad.write_text("k.K,seed\n0.01\n")
    with pytest.raises(DiagramError, match="bad.csv:2"):
        read_list(bad)
    child = tmp_path / "swept.yaml"
    child.write_text(f"extends: {(tmp_path.cwd() / LOOP).resolve()}\n"
                     "sweep:\n  grid: {k.K: 'logspace(-2, -1, 4)', seed: [0, 1]}\n  chunk: 3\n"
                     "  window: [1.0, 2.0]\n  metrics: {E: e.y}\n")
    plan = make_plan(child)
    assert plan.names == ["k.K", "seed"] and len(plan.configs) == 8
    assert [len(c.configs) for c in plan.chunks] == [3, 3, 2]
    assert (plan.metrics.start, plan.metrics.stop, plan.metrics.names) == (1.0, 2.0, ["E"])


def test_default_chunk_is_250_rows():
    """The README's "chunks of --chunk, default 250"."""
    plan = make_plan(LOOP, grid=[parse_grid_option("k.K=linspace(0.01,0.06,300)")])
    assert [len(c.configs) for c in plan.chunks] == [250, 50]



SAMPLED = "diagrams/sampled_data.yaml"   # hybrid: its solver integrates the plant
SUBSYSTEM_LOOP = "examples/subsystems/loop.yaml"
METRIC = {"E": "ref.y - plant.y"}


def test_a_solver_setting_is_a_sweep_axis_as_it_is_an_override():
    plan = make_plan(SAMPLED, grid=[parse_grid_option("solver.method=RK45,rk4")], metrics=METRIC)
    assert plan.per_row == {"solver.method": False}
    got = [(c.configs, plan.chunk_spec(c)[0].solver.method) for c in plan.chunks]
    assert got == [([("RK45",)], "RK45"), ([("rk4",)], "rk4")]
    assert len({c.key for c in plan.chunks}) == 2
    with pytest.raises(DiagramError, match="unknown solver setting 'nosuch'; known: method"):
        make_plan(SAMPLED, grid=[parse_grid_option("solver.nosuch=1,2")], metrics=METRIC)
    with pytest.raises(DiagramError, match="sweep axis solver.method: 'solver.method' must be "
                                           "one of .*, got 'nosuch'"):
        make_plan(SAMPLED, grid=[parse_grid_option("solver.method=RK45,nosuch")], metrics=METRIC)


def test_an_unknown_block_error_lists_no_subsystem_port_blocks():
    with pytest.raises(DiagramError, match="unknown block") as info:
        make_plan(SUBSYSTEM_LOOP, grid=[parse_grid_option("nope.K=1,2")], metrics=METRIC)
    listed = info.value.message.split("blocks are: ")[1].split(", ")
    assert "ctl/p" in listed and "plant" in listed
    assert "ctl/e" not in listed and "ctl/u" not in listed


def test_each_row_of_a_solver_axis_runs_as_the_same_override_does():
    from blocks.sweep import sweep

    table = sweep(SAMPLED, grid={"solver.method": ["RK45", "rk4"]}, metrics=METRIC,
                  overrides=["duration=0.5"], progress=False)
    for method, measured in zip(table["solver.method"], table["E"]):
        alone = sweep(SAMPLED, grid={"seed": [0]}, metrics=METRIC, progress=False,
                      overrides=["duration=0.5", f"solver.method={method}"])
        assert measured == alone["E"][0], method
    assert table["E"][0] != table["E"][1]   # the two methods' integrations differ
