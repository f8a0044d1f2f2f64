"""The library's newer blocks are where users look: `blocks list`, the JSON Schema, and a
diagram file that wires them, which the schema accepts and the loader builds and runs."""
from __future__ import annotations

import jsonschema
import numpy as np
import pytest

from blocks import catalog
from blocks.core import Simulator
from blocks.describe import summary_lines
from blocks.io import diagram_from_text
from blocks.io.located_yaml import load_located
from blocks.io.schema import diagram_schema
from blocks.io.spec import _plain

NEW = ("Product", "Abs", "MinMax", "Switch", "DeadZone", "Quantizer", "RateLimiter", "Lookup1D",
       "Clock", "Ramp", "Pulse", "SquareWave", "Table", "Noise", "TransportDelay", "Function")

DIAGRAM = """\
T: 0.01
duration: 1.0
seed: 3
batch: 2
blocks:
  clock: {type: Clock}
  ramp:  {type: Ramp, params: {slope: 2.0, start: 0.2}}
  pulse: {type: Pulse, params: {period: 0.1, duty: 0.3}}
  sq:    {type: SquareWave, params: {period: 0.2, amplitude: {per_row: [1.0, 2.0]}}}
  tab:   {type: Table, params: {time: [0, 0.5], values: [[0, 1], [1, 0]], interpolation: linear}}
  noise: {type: Noise, params: {psd: 1.0e-4}}
  prod:  {type: Product, params: {ops: "*/"}}
  abs:   {type: Abs}
  mm:    {type: MinMax, params: {function: max, count: 2}}
  sw:    {type: Switch, params: {threshold: [0.0, 0.5]}}
  dz:    {type: DeadZone, params: {lower: -0.1, upper: 0.1}}
  q:     {type: Quantizer, params: {interval: 0.25}}
  rl:    {type: RateLimiter, params: {rising: 1.0, falling: -2.0}}
  lut:   {type: Lookup1D, params: {breakpoints: [-1, 0, 1], values: [1, 0, 1]}}
  delay: {type: TransportDelay, params: {ticks: 5}}
wires:
  - ramp.y -> prod.u1
  - clock.y -> mm.u1
  - sq.y -> prod.u2
  - pulse.y -> mm.u2, sw.u2
  - prod.y -> abs.u
  - abs.y -> sw.u1
  - noise.y -> sw.u3, lut.u
  - sw.y -> dz.u
  - dz.y -> q.u
  - q.y -> rl.u
  - rl.y -> delay.u
"""


def test_the_new_blocks_are_listed_with_their_summaries():
    listed = {line.split()[0]: line for line in summary_lines(catalog.registry())}
    for name in NEW:
        assert name in listed and catalog.registry().get(name).summary in listed[name]


def test_a_diagram_of_the_new_blocks_validates_builds_and_runs():
    schema = diagram_schema(catalog.registry())
    for name in NEW:
        assert schema["$defs"][name]["properties"]["type"] == {"const": name}
    jsonschema.validate(_plain(load_located(DIAGRAM, "<new blocks>")), schema)
    res = Simulator(diagram_from_text(DIAGRAM)).run()
    assert res["delay.y"].shape == (100, 2, 1)
    assert np.all(np.isfinite(res["delay.y"]))
    # the schema knows the parameters: a misspelt one is refused before the loader sees it
    bad = _plain(load_located(DIAGRAM.replace("interval: 0.25", "intervall: 0.25"), "<bad>"))
    assert not jsonschema.Draft202012Validator(schema).is_valid(bad)


def test_without_noise_the_diagram_runs_in_the_native_tick_loop_with_numpy_s_bits():
    """Every new block but Noise and Function describes its tick; a diagram of them runs its
    whole loop in C on the compiled engine, bit for bit as numpy does (where a compiler is)."""
    from blocks.core import engines

    text = DIAGRAM.replace("{type: Noise, params: {psd: 1.0e-4}}", "{type: Ramp, params: {slope: -1.0}}")
    if engines.engine_that_runs("compiled") != "compiled":
        pytest.skip("the compiled engine is unavailable here (CI has a C compiler)")
    numpy_run = Simulator(diagram_from_text(text), engine="numpy").run()
    compiled_run = Simulator(diagram_from_text(text), engine="compiled").run()
    assert compiled_run.meta["tick_loop"] == "native"
    assert len(numpy_run.names) == 15  # every output of the 15 blocks
    for name in numpy_run.names:
        np.testing.assert_array_equal(compiled_run[name], numpy_run[name], err_msg=name)
