"""A fixture that runs one block alone, its inputs played from arrays."""
from __future__ import annotations

import numpy as np
import pytest

from blocks.core import Block, DiagramBuilder, Param, Simulator


class Series(Block):
    """Test-only source: row k of ``data`` ((n, width), or (n, batch, width) one per row) at
    tick k."""

    data = Param(kind="object")

    def setup(self):
        self.add_output("y", np.shape(self.data)[-1], depends_on=())

    def outputs(self, t, ctx):
        ctx.y[...] = self.data[int(round(t / ctx.T))]


def run_block(block, inputs=None, n=20, batch=1, T=0.01, seed=0, engine="numpy", meta=None):
    """Run ``block`` alone for ``n`` ticks, input port -> data ((n,), (n, width) or (n, batch,
    width)); {output: (n, batch, width)}. ``meta``: a dict that gets the run's metadata."""
    b = DiagramBuilder(T)
    b.add("blk", block)
    for port, data in (inputs or {}).items():
        data = np.asarray(data, dtype=float)
        b.add(f"src_{port}", Series(data=data[:, None] if data.ndim == 1 else data))
        b.connect(f"src_{port}.y", f"blk.{port}")
    d = b.build()
    res = Simulator(d, batch=batch, seed=seed, engine=engine).run(steps=n)
    if meta is not None:
        meta.update(res.meta)
    return {port: res[f"blk.{port}"] for port in d.blocks["blk"].output_ports}


@pytest.fixture
def run_alone():
    """:func:`run_block`."""
    return run_block
