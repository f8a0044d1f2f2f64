"""Batches survive a diverging row: it is frozen and reported, the other rows run on."""
from pathlib import Path

import numpy as np
import pytest

import blocks
from blocks.core import Block, DiagramBuilder, DiagramError, DivergenceError, Results, Simulator
from blocks.core.params import Param, ParamError, PerRow
from blocks.library import Constant, Gain, Integrator

from test_semantics import BadOutput, T, bad_output_diagram

LOOP = Path(__file__).resolve().parents[1] / "diagrams" / "first_order_loop.yaml"  # k = 300 /s diverges


def test_a_diverging_row_is_frozen_and_the_others_run_on(tmp_path):
    sim = Simulator(bad_output_diagram(tick=6, row=1), batch=3)
    res = sim.run(steps=20)
    assert res.status == "complete" and len(res) == 20
    assert res.diverged_rows == [1]
    (d,) = res.divergences
    assert (d["row"], d["tick"], d["signal"], d["block"]) == (1, 6, "bad.y", "bad")
    assert d["time"] == pytest.approx(6 * T) and np.isnan(d["value"])
    assert "diverged at t = 0.06 s (tick 6)" in d["message"] and "batch row 1" in d["message"]
    assert res.diverged_at(1) == pytest.approx(6 * T) and res.diverged_at(0) is None
    clean = Simulator(bad_output_diagram(tick=10**6, row=1), batch=3).run(steps=20)
    for sig in ("i.y", "bad.y", "after.y"):
        # the other rows are untouched, bit for bit
        np.testing.assert_array_equal(res[sig][:, [0, 2]], clean[sig][:, [0, 2]])
        # the diverged row: as computed up to its tick, then frozen at that tick's values
        np.testing.assert_array_equal(res[sig][:6, 1], clean[sig][:6, 1])
        np.testing.assert_array_equal(res[sig][6:, 1], np.broadcast_to(res[sig][6, 1], res[sig][6:, 1].shape))
    assert np.isnan(res["after.y"][-1, 1, 1])
    np.testing.assert_array_equal(sim.signal("i.y")[1], res["i.y"][6, 1])
    back = Results.load(res.save(tmp_path / "r.npz"))
    assert back.diverged_rows == [1] and back.divergences[0]["tick"] == 6
    np.testing.assert_array_equal(back["after.y"], res["after.y"])
    sim.reset()
    assert sim.run(steps=3).diverged_rows == []


class TicksOfRowZero(Block):
    """Counts ticks in its state; every row's output reads row 0's count, as a block whose
    flag is shared by the batch does (the NN's 'primed')."""

    def setup(self):
        self.add_output("y", 1, depends_on=())
        self.add_state("n", 1)

    def outputs(self, t, ctx):
        ctx.y[...] = ctx.n[0, 0]

    def update(self, t, ctx):
        ctx.n += 1.0


def test_a_frozen_row_does_not_change_what_other_rows_see():
    def diagram(tick):
        b = DiagramBuilder(T)
        b.add("src", Constant(value=[1.0, 2.0]))
        b.add("bad", BadOutput(tick=tick, row=0))
        b.add("count", TicksOfRowZero())
        b.connect("src.y", "bad.u")
        return b.build()

    res = Simulator(diagram(3), batch=2).run(steps=10)
    assert res.diverged_rows == [0]
    np.testing.assert_array_equal(res["count.y"][:, 1, 0], np.arange(10))


def test_the_run_stops_when_every_row_has_diverged():
    b = DiagramBuilder(T)
    b.add("c", Constant(value=[1.0, -3.0]))
    b.add("i", Integrator(method="forward"))
    b.add("g", Gain(K=1.0))
    b.connect("c.y", "i.u")
    b.connect("i.y", "g.u")
    b.limit("g.y", 0.1)
    d = b.build()
    with pytest.raises(DivergenceError, match="all 2 batch rows diverged; the last: diverged at") as info:
        Simulator(d, batch=2).run(steps=100)
    # |i.y[1]| = 3·k·T exceeds 0.1 at k = 4 in both rows
    assert len(info.value.results) == 5
    assert info.value.results.diverged_rows == [0, 1]


def test_per_row_values_are_explicit_and_counted():
    gain = Param(1.0, kind="array", ndim=(0, 1), per_row=True)
    assert gain.coerce([1.0, 2.0, 3.0]).shape == (3,)          # a plain list is a vector
    rows = gain.coerce({"per_row": [1.0, [1.0, 2.0, 3.0]]})   # one value per row
    assert isinstance(rows, PerRow) and len(rows) == 2 and rows[1].shape == (3,)
    assert Param(0.1, per_row=True).coerce([0.1, 0.2]) == PerRow([0.1, 0.2])  # numbers: shorthand
    with pytest.raises(ParamError, match="cannot vary per batch row"):
        Param(1.0).coerce({"per_row": [1.0, 2.0]})
    with pytest.raises(ParamError, match="per-row value 1"):
        gain.coerce({"per_row": [1.0, "x"]})
    with pytest.raises(DiagramError, match=r"block 'k', parameter 'K'.*2 per-row values "
                                           r"but the batch has 3 rows"):
        d = blocks.load_diagram(LOOP, ["k.K={per_row: [5, 300]}"])
        Simulator(d, batch=3)


@pytest.mark.study  # the arm plant's row_groups
def test_count_messages_have_one_wording_and_say_row_for_one_row():
    """row_values and the blocks' own count checks (Block.row_groups, Step's and Saturation's
    check_row_counts) share count_message: "1 row", not "1 rows"."""
    from blocks.core.params import row_values

    with pytest.raises(ValueError, match=r"^has 2 per-row values but the batch has 1 row$"):
        row_values(PerRow([1.0, 2.0]), 1)
    with pytest.raises(ValueError, match=r"^has 2 per-row values but the batch has 3 rows$"):
        row_values(PerRow([1.0, 2.0]), 3)
    # the arm plant reads its per-row parameters with row_groups: counts that disagree are
    # the count error of the one that is not the diagram's batch, located where it is set
    two, three = "plant.payload_mass={per_row: [0, 5]}", "plant.coulomb={per_row: [0, 1, 2]}"
    with pytest.raises(DiagramError, match=r"--set plant.payload_mass=.*block 'plant', parameter "
                                           r"'payload_mass': has 2 per-row values but the batch "
                                           r"has 1 row$"):
        blocks.load_diagram("diagrams/ct_only.yaml", [two, three])
    with pytest.raises(DiagramError, match=r"--set plant.coulomb=.*parameter 'coulomb': has 3 "
                                           r"per-row values but the batch has 2 rows$"):
        blocks.load_diagram("diagrams/ct_only.yaml", [two, three, "batch=2"])


@pytest.mark.study
def test_row_i_of_a_batch_equals_it_run_alone():
    """Scheme B, one batch row per (η, payload, K_P, seed); row 1 diverges at once and must not
    disturb rows 0 and 2, which equal their configurations run alone."""
    rows = [dict(eta=0.06, mass=10.0, kp=100.0, seed=0), dict(eta=3.0, mass=10.0, kp=100.0, seed=1),
            dict(eta=0.03, mass=0.0, kp=[80.0, 100.0, 120.0], seed=2)]
    per_row = [f"nn.eta={[r['eta'] for r in rows]}",
               f"plant.payload_mass={{per_row: {[r['mass'] for r in rows]}}}",
               f"ct.K_P={{per_row: {[r['kp'] for r in rows]}}}", "duration=1.0"]
    d = blocks.load_diagram("diagrams/scheme_b.yaml", per_row)
    batch = Simulator(d, batch=3, seed=[r["seed"] for r in rows]).run(1.0)
    assert batch.diverged_rows == [1]
    for i, r in enumerate(rows):
        alone = blocks.load_diagram("diagrams/scheme_b.yaml", [f"nn.eta={r['eta']}", f"plant.payload_mass={r['mass']}",
                                                               f"ct.K_P={r['kp']}", "duration=1.0"])
        sim = Simulator(alone, seed=r["seed"])
        if i == 1:
            with pytest.raises(DivergenceError) as info:
                sim.run(1.0)
            solo, d1 = info.value.results, batch.divergences[0]
            assert (d1["tick"], d1["signal"]) == (len(solo) - 1, info.value.signal)
            assert d1["message"].replace("batch row 1", "batch row 0") == str(info.value)
        else:
            solo = sim.run(1.0)
        for sig in ("plant.q", "nn.phi_p", "ct.tau"):
            np.testing.assert_allclose(batch[sig][:len(solo), i], solo[sig][:, 0], rtol=1e-9, atol=1e-11)


def test_cli_names_each_diverged_row_and_keeps_the_batch(tmp_path, capsys):
    from blocks.cli import main

    code = main(["run", str(LOOP), "--set", "duration=0.1", "--set", "batch=2",
                 "--set", "k.K={per_row: [5, 300]}", "--out", str(tmp_path)])
    assert code == 1
    assert "diverged at t = 0.07 s (tick 7): |e.y|" in capsys.readouterr().err
    res = Results.load(tmp_path / "results.npz")
    assert len(res) == 10 and res.diverged_rows == [1] and np.all(np.isfinite(res["y.y"][:, 0]))
