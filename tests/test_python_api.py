"""The Python API and the CLI are one program: a diagram file's settings are the diagram's, and
`blocks run` and `blocks.simulate(blocks.load_diagram(f))` give the same numbers and metadata."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import blocks
from blocks import DiagramError, Results, Simulator
from blocks.cli import main

ROOT = Path(__file__).resolve().parents[1]
DIAGRAMS = sorted((ROOT / "diagrams").glob("*.yaml"))
LQR = ROOT / "diagrams" / "example_lqr.yaml"  # the one shipped diagram of library blocks; the others are the study's
SHIPPED = [pytest.param(p, id=p.stem, marks=[] if p == LQR else [pytest.mark.study]) for p in DIAGRAMS]


def comparable(meta: dict) -> dict:
    return {k: v for k, v in meta.items() if k != "created"}


def cli_and_python(path: Path, overrides: list[str], tmp_path: Path) -> tuple[Results, Results]:
    out = tmp_path / path.stem
    args = ["run", str(path), "--out", str(out), "--no-progress"]
    for o in overrides:
        args += ["--set", o]
    assert main(args) in (0, 1)  # 1: a diagram whose run diverges (saved all the same)
    from_cli = Results.load(out / "results.npz")
    try:
        from_python = blocks.simulate(blocks.load_diagram(path, overrides))
    except blocks.DivergenceError as exc:
        from_python = exc.results
    # through the same file format, so both metadata went through JSON
    return from_cli, Results.load(from_python.save(tmp_path / f"{path.stem}-python.npz"))


def assert_same(a: Results, b: Results) -> None:
    assert a.names == b.names
    np.testing.assert_array_equal(a.t, b.t)
    for name in a.names:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    assert comparable(a.meta) == comparable(b.meta)


@pytest.mark.parametrize("path", SHIPPED)
def test_cli_and_python_agree_on_every_shipped_diagram(path, tmp_path, request):
    # the LQR example runs its file's duration; the paper's loops a shortened one (their full
    # runs are what tests/experiments pins)
    overrides = [] if path == LQR else ["duration=0.2"]
    if "type: FMU" in path.read_text():  # the FMU it names is built, not shipped
        overrides += request.getfixturevalue("shipped_fmu_sets")[path.name]
    from_cli, from_python = cli_and_python(path, overrides, tmp_path)
    assert_same(from_cli, from_python)
    if path.name == "scheme_b_controller.yaml":  # the controller alone, its inputs q = 0 rad,
        assert len(from_cli) == 1  # is 3.2 rad off the trajectory: its limit ends tick 0
        assert from_cli.meta["status"] == "diverged"
        return
    assert len(from_cli) == round((8.0 if path == LQR else 0.2) / from_cli.meta["T"])


@pytest.mark.study  # scheme_b: its seed sets the network's initial weights
def test_the_files_seed_batch_and_duration_are_the_defaults(tmp_path):
    child = tmp_path / "b_seeded.yaml"
    child.write_text(f"extends: {ROOT / 'diagrams' / 'scheme_b.yaml'}\n"
                     "seed: [5, 6]\nbatch: 2\nduration: 0.05\n")
    from_cli, from_python = cli_and_python(child, [], tmp_path)
    assert_same(from_cli, from_python)
    assert from_cli.meta["seeds"] == [5, 6] and from_cli.meta["batch"] == 2
    assert len(from_cli) == 10 and from_cli.meta["duration"] == pytest.approx(0.05)
    # and they are what decide the numbers: seed 0 gives other initial weights
    other = blocks.simulate(blocks.load_diagram(child), seed=[0, 0])
    assert not np.array_equal(other["nn.phi_p"], from_python["nn.phi_p"])
    d = blocks.load_diagram(child)
    assert (d.duration, d.seed, d.batch) == (0.05, (5, 6), 2)
    assert d.texts[str(child)] == child.read_text() and len(d.files) == 3  # a, b, child
    res = Simulator(d).run()  # no arguments: the file's settings
    np.testing.assert_array_equal(res["plant.q"], from_python["plant.q"])


def test_a_built_diagram_is_read_only():
    d = blocks.load_diagram(LQR)
    with pytest.raises(AttributeError, match="read-only"):
        d.T = 99
    with pytest.raises(AttributeError, match="read-only"):
        d.duration = 1.0
    with pytest.raises(TypeError):
        d.blocks["extra"] = d.blocks["K"]
    with pytest.raises(TypeError):
        d.texts[str(LQR)] = ""
    with pytest.raises(TypeError):
        d.widths["K.y"] = 7
    assert d.T == 0.005 and "extra" not in d.blocks


def test_a_block_belongs_to_one_diagram():
    from blocks.library import Constant, Gain
    g = Gain(K=2.0)
    first = blocks.build(0.1, {"c": Constant(value=[1.0]), "g": g}, ["c.y -> g.u"])
    with pytest.raises(DiagramError, match="already belongs to diagram"):
        blocks.DiagramBuilder(0.1).add("other", g)
    assert first.blocks["g"].name == "g"  # the first diagram is untouched


def test_a_diagram_without_duration_needs_one_from_python():
    from blocks.library import Constant
    d = blocks.build(0.1, {"c": Constant(value=[1.0])}, [])
    with pytest.raises(DiagramError, match="sets no duration"):
        Simulator(d).run()
    assert len(Simulator(d).run(0.5)) == 5 and len(blocks.simulate(d, steps=3)) == 3


@pytest.mark.parametrize("seed", [-1, 1.7, "3", 2 ** 70, True, [0, -1]])
def test_bad_seeds_are_refused_alike(seed, tmp_path):
    d = blocks.load_diagram(LQR)
    with pytest.raises(DiagramError, match="'seed' must be a non-negative integer"):
        Simulator(d, seed=seed)
    with pytest.raises(DiagramError, match="'seed' must be a non-negative integer"):
        blocks.simulate(d, seed=seed, steps=1)
    # the YAML reads "3" quoted as a string, 1.7 as a float: the same error from a file
    text = LQR.read_text().replace("seed: 0", f"seed: {seed!r}".replace("'", '"'))
    f = tmp_path / "seeded.yaml"
    f.write_text(text)
    with pytest.raises(DiagramError, match="'seed' must be a non-negative integer"):
        blocks.load_diagram(f)


def test_durations_follow_one_rule_in_python_and_cli(tmp_path, capsys):
    d = blocks.load_diagram(LQR)  # T = 5 ms
    with pytest.raises(DiagramError, match="not a whole number of samples") as info:
        Simulator(d).run(0.0123)
    assert "use 0.01 or 0.015" in str(info.value)
    assert main(["run", str(LQR), "--out", str(tmp_path), "--duration", "0.0123"]) == 2
    assert "not a whole number of samples" in capsys.readouterr().err
    for bad in (0.0, -1.0, float("nan"), 0.001):
        with pytest.raises(DiagramError):
            Simulator(d).run(bad)
    # whole numbers of samples in decimal round-off are fine; the end time is not a tick
    res = Simulator(d).run(8.0)
    assert len(res) == 1600 and res.t[-1] == pytest.approx(8.0 - 0.005)


def test_build_diagram_of_a_spec_knows_every_shipped_block_type(shipped_fmu_sets):
    from blocks.io import build_diagram, load_spec
    from blocks.io.spec import apply_overrides

    for path in DIAGRAMS:  # robot, NN, FMU and generic blocks, no catalog import needed
        overrides = shipped_fmu_sets[path.name] if "type: FMU" in path.read_text() else []
        d = build_diagram(apply_overrides(load_spec(path), overrides))
        assert d.blocks.keys() == blocks.load_diagram(path, overrides).blocks.keys()


def test_kernels_without_the_method_are_an_error():
    from functools import partial

    class FastOnly(blocks.Block):
        def setup(self):
            self.add_input("u", 1)
            self.add_output("y", 1)

        def kernels(self, ctx):
            return [partial(np.multiply, ctx.u, 2.0, ctx.y)], None

    from blocks.library import Constant
    d = blocks.build(0.1, {"c": Constant(value=[1.0]), "f": FastOnly()}, ["c.y -> f.u"])
    with pytest.raises(DiagramError, match="kernels.*no outputs\\(\\) method") as info:
        Simulator(d)
    assert info.value.block == "f"


def test_an_external_input_is_written_from_outside_only():
    from blocks.library import Inport

    class Computed(Inport):
        type_name = "ComputedInport"

        def outputs(self, t, ctx):
            ctx.y[...] = t

    with pytest.raises(DiagramError, match="external input"):
        Simulator(blocks.build(0.1, {"i": Computed()}, []))
    sim = Simulator(blocks.build(0.1, {"i": Inport(width=2)}, []))
    sim.set_input("i", [1.0, 2.0])
    np.testing.assert_array_equal(sim.run(steps=2)["i.y"][:, 0], [[1.0, 2.0], [1.0, 2.0]])
