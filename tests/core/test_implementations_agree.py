"""Every block type with more than one implementation: they agree on random inputs and states.

Two kinds of second implementation exist (README, "Engines"): an engine's registered
implementation of a block (``@implementation(Block, "compiled")``), which agrees with the
block's numpy code to round-off, and the C of the operations a block describes its tick with
(``Block.tick_ops``), which the compiled engine's native loop runs bit for bit as numpy does.
The block types come from the registry, plugins included, so a new block with a second
implementation is checked without a test of its own. Each is driven alone, its inputs from
Inports set to random values every tick; the states it reaches after some random ticks are the
random states the rest of the run starts from.
"""
from __future__ import annotations

import numpy as np
import pytest

from blocks import catalog
from blocks.core import Block, DiagramBuilder, Simulator, engines
from blocks.library import Inport

BATCH, WARMUP, TICKS, T = 4, 15, 25, 0.005


#: configurations beyond a type's example_params that take other paths through the code (names
#: of types that are not registered, a plugin's absent, are ignored)
CONFIGURATIONS = {
    "Gain": [{"K": [1.0, -2.0, 0.5]}, {"K": {"per_row": [1.0, 2.0, -1.0, 0.5]}}],
    "Integrator": [{"method": "backward"}, {"method": "trapezoidal", "initial": 0.5}],
    "Differencer": [{"initial": 0.25}],
    "Saturation": [{"lower": -0.3, "upper": [0.2, 0.4, 0.6]}],
    "Sum": [{"signs": "+-+"}],
    "Product": [{"ops": "*/"}, {"ops": "/*/"}],
    "MinMax": [{"function": "max"}, {"count": 3}],
    "Switch": [{"criterion": ">", "threshold": 0.2}, {"criterion": "!=0"},
               {"threshold": {"per_row": [-0.5, 0.0, 0.25, 0.5]}}],
    "DeadZone": [{"lower": [-0.2, -0.1, -0.4], "upper": 0.3},
                 {"lower": {"per_row": [-0.1, -0.2, -0.3, -0.4]}, "upper": 0.1}],
    "Quantizer": [{"interval": [0.1, 0.25, 1.0]}, {"interval": {"per_row": [0.1, 0.2, 0.3, 0.4]}}],
    "RateLimiter": [{"initial": 0.5}, {"rising": [10.0, 20.0, 40.0], "falling": -30.0},
                    {"rising": {"per_row": [5.0, 10.0, 20.0, 40.0]}}],
    "Lookup1D": [{"extrapolation": "linear"}, {"interpolation": "flat"},
                 {"values": {"per_row": [[1, 0, 4], [0, 1, 2], [-1, 2, 0], [3, 3, 3]]}}],
    "Clock": [{"every": 3}],
    "Ramp": [{"slope": [1.0, -2.0], "start": 0.05, "offset": 0.5},
             {"start": {"per_row": [0.0, 0.02, 0.05, 0.5]}}],
    "Pulse": [{"period": 0.02, "delay": 0.01, "duty": 0.25, "high": [1.0, 2.0], "low": -1.0},
              {"period": 0.03, "every": 2, "high": {"per_row": [1.0, 2.0, 3.0, 4.0]}}],
    "SquareWave": [{"period": 0.04, "delay": 0.015, "amplitude": 2.0, "offset": 0.5}],
    "Table": [{"time": [0.0, 0.05, 0.1], "values": [[0, 1], [1, 3], [2, -1]], "interpolation": "linear"},
              {"time": [0.0, 0.05, 0.1], "values": {"per_row": [[0, 1, 2], [1, 1, 1], [0, 1, 2], [3, 2, 1]]}}],
    "TransportDelay": [{"ticks": 4, "initial": [0.5, -0.5, 1.0]}, {"ticks": 2, "every": 3}],
    "NNPrefilter": [{"freeze_after": 0.05}, {"phi": "pd"}, {"gradient": "literal", "activation": "sigmoid"},
                    {"eta": {"per_row": [0.01, 0.02, 0.03, 0.04]}, "input_scale": 0.5}],
    "PumaPlant": [{"q0": [0.1, 0.2, -0.3], "qd0": [0.0, 0.1, 0.0], "payload_mass": {"per_row": [0, 1, 2, 3]}}],
    "ComputedTorque": [{"K_P": {"per_row": [50.0, 100.0, 150.0, 200.0]}, "payload_mass": 2.0, "coulomb": 1.0}],
}


def _types_with(kind: str) -> list[tuple[type, str, dict, int]]:
    """(block type, engine, parameters): registered implementations, or blocks describing
    tick_ops, each with its example parameters and the configurations above."""
    registry = catalog.registry()
    found = []
    for name in registry:
        cls = registry.get(name)
        if kind == "implementation":
            pairs = [(cls, e) for e in engines.engine_names()
                     if e not in (engines.AUTO, engines.NUMPY) and engines.implementation_for(cls, e)]
        else:
            pairs = [(cls, "compiled")] if cls.tick_ops is not Block.tick_ops else []
        for cls, engine in pairs:
            for j, params in enumerate([{}, *CONFIGURATIONS.get(name, [])]):
                found.append((cls, engine, {**cls.example_params, **params}, j))
    return found


def _params(found: list[tuple[type, str, dict, int]]) -> list:
    """pytest parameters of (block type, engine, parameters), named by the type, the engine and
    the configuration's place among the type's (the same names with or without a plugin); a
    type of the study's (a module of blocks.jung_hsia, a plugin) is marked ``study``."""
    return [pytest.param(cls, engine, params, id=f"{cls.__name__}-{engine}-{j}",
                         marks=[pytest.mark.study] if cls.__module__.startswith("blocks.jung_hsia.") else [])
            for cls, engine, params, j in found]


def _alone(cls, params: dict) -> DiagramBuilder:
    """The block with ``params``, each input driven by an Inport of its width (3 where the
    block takes its width from the driver)."""
    b = DiagramBuilder(T, batch=BATCH)
    blk = b.add("x", cls(**params))
    for port, spec in blk.inputs.items():
        b.add(f"in_{port}", Inport(width=spec.width or 3))
        b.connect(f"in_{port}.y", f"x.{port}")
    b.record(*[f"x.{p}" for p in blk.output_ports])
    return b


def _drive(sim: Simulator, inputs: list[dict]) -> list[np.ndarray]:
    """The block's outputs and states after each tick of random inputs."""
    blk = sim.diagram.blocks["x"]
    seen = []
    for values in inputs:
        for port, value in values.items():
            sim.set_input(f"in_{port}.y", value)
        sim.step(1)
        seen.append(np.concatenate([sim.signal(f"x.{n}") for n in (*blk.output_ports, *blk.states)],
                                   axis=1))
    return seen


def _random_inputs(sim: Simulator, seed: int) -> list[dict]:
    rng = np.random.default_rng(seed)
    blk = sim.diagram.blocks["x"]
    return [{p: 0.5 * rng.standard_normal((BATCH, sim.view(f"x.{p}").shape[1])) for p in blk.inputs}
            for _ in range(WARMUP + TICKS)]


def _runs(cls, engine: str, params: dict):
    diagram = _alone(cls, params).build()
    reference = Simulator(diagram, batch=BATCH, seed=5, engine="numpy")
    other = Simulator(diagram, batch=BATCH, seed=5, engine=engine)
    inputs = _random_inputs(reference, 11)
    return reference, other, _drive(reference, inputs), _drive(other, inputs)


IMPLEMENTED = _params(_types_with("implementation"))
DESCRIBED = _params(_types_with("ops"))


def test_the_registry_has_blocks_of_both_kinds():
    """The checks below are not vacuous: the toolkit's own blocks describe their ticks."""
    assert {param.values[0].__name__ for param in DESCRIBED} >= {
        "Sum", "Gain", "UnitDelay", "Differencer", "Integrator", "Mux", "Saturation", "Product",
        "MinMax", "Abs", "Switch", "DeadZone", "Quantizer", "RateLimiter", "Lookup1D", "Clock", "Ramp",
        "Pulse", "SquareWave", "Table", "TransportDelay"}


@pytest.mark.parametrize("cls, engine, params", IMPLEMENTED)
def test_a_registered_implementation_agrees_with_numpy(cls, engine, params):
    if engines.engine_that_runs(engine) != engine:
        pytest.skip(f"the {engine} engine is unavailable here (CI has a C compiler)")
    reference, other, a, b = _runs(cls, engine, params)
    assert other.plan.engines["x"] == engine  # the implementation did run
    # to round-off, which 40 ticks of random forcing of an on-line learner grow to a few 1e-12
    # (the paper's loops agree to 1e-12 over whole runs: tests/jung_hsia/compiled/test_engine.py)
    for k, (x, y) in enumerate(zip(a, b)):
        np.testing.assert_allclose(y, x, rtol=1e-10, atol=1e-10, err_msg=f"tick {k}")


@pytest.mark.parametrize("cls, engine, params", DESCRIBED)
def test_the_c_of_a_block_s_tick_ops_is_bit_identical_to_numpy(cls, engine, params):
    if engines.engine_that_runs(engine) != engine:
        pytest.skip(f"the {engine} engine is unavailable here (CI has a C compiler)")
    reference, other, a, b = _runs(cls, engine, params)
    if other.meta["tick_loop"] != "native":
        ops = other.diagram.blocks["x"].tick_ops(other.contexts["x"])
        assert ops == (None, None), f"{cls.__name__} gives operations but the native loop refused them"
        pytest.skip(f"{cls.__name__}'s default configuration has no operations (numpy's own order)")
    for k, (x, y) in enumerate(zip(a, b)):
        np.testing.assert_array_equal(y, x, err_msg=f"tick {k}")
