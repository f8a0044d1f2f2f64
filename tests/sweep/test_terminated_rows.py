"""A sweep row that a block ended (RunTerminated, e.g. an FMU's terminateSimulation) has no
complete metrics: they are NaN, ``terminated_at`` says when, and its message says which block
ended it, as for a diverged row."""
import numpy as np
import pytest

from blocks import catalog
from blocks.core import Block, Param, RunTerminated
from blocks.core.registry import Registry
from blocks.sweep import make_plan, run_plan
from blocks.sweep.axes import parse_grid_option

# i.y = 0.1·value·k: the row with value 5 passes 2 at tick 5 and is ended there
DIAGRAM = """
T: 0.1
duration: 1.0
blocks:
  c: {type: Constant, params: {value: 1.0}}
  i: {type: Integrator, params: {method: forward}}
  end: {type: EndAbove, params: {bound: 2.0}}
wires:
  - c.y -> i.u
  - i.y -> end.u
record: [i.y]
sweep:
  metrics: {E: c.y}
  window: [0.0, 1.0]
"""


class EndAbove(Block):
    """Ends the rows whose input exceeds ``bound``, in its update."""

    bound = Param(kind="float", doc="the input above which a row ends")

    def setup(self):
        self.add_input("u", 1)
        self.add_state("seen", 1)

    def update(self, t, ctx):
        ctx.seen[...] = ctx.u
        rows = np.flatnonzero(ctx.u[:, 0] > self.bound)
        if rows.size:
            raise RunTerminated(f"u > {self.bound:g}", block=ctx.name, time=t, rows=rows)


@pytest.fixture
def with_end_above(monkeypatch):
    shipped = catalog.registry()
    registry = Registry(dict(shipped.types))
    registry.register(EndAbove)
    monkeypatch.setattr(catalog, "registry", lambda: registry)


def test_a_row_a_block_ended_has_nan_metrics_a_time_and_a_message(tmp_path, with_end_above):
    path = tmp_path / "ends.yaml"
    path.write_text(DIAGRAM)
    plan = make_plan(path, grid=[parse_grid_option("c.value=1.0,5.0")])
    res = run_plan(plan, tmp_path / "sweep")
    t = res.table
    np.testing.assert_array_equal(t["E"], [10.0, np.nan])  # Σ 1² over 10 ticks; ended: none
    assert np.isnan(t["final_error"][1]) and np.isnan(t["diverged_at"]).all()
    np.testing.assert_allclose(t["terminated_at"], [np.nan, 0.5], rtol=0, atol=1e-12)
    assert res.messages[0] == ""
    assert res.messages[1].startswith("ended at t = 0.5 s by block 'end': u > 2")
    csv = (tmp_path / "sweep" / "summary.csv").read_text().splitlines()
    assert csv[0] == "c.value,E,diverged_at,terminated_at,final_error"
    assert csv[2].split(",")[1:] == ["", "", "0.5", ""]
    assert "1 ended by a block" in (tmp_path / "sweep" / "summary.md").read_text()
