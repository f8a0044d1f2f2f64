"""Properties of the scheduler on random diagrams (hypothesis).

Random blocks with random numbers of inputs and outputs and random per-port feedthrough; every
output has its own ``compute`` so it is scheduled on its own.
"""
from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from blocks.core import Block, DiagramBuilder, DiagramError, Param, Simulator

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


class Node(Block):
    """Test-only block. ``n_in`` inputs i0.., outputs o0.. with ``deps[j]`` the inputs o_j reads
    at the same tick. o_j = 1 + j + (sum of the inputs it reads)."""

    n_in = Param(0, kind="int", minimum=0)
    deps = Param((), kind="object")

    def setup(self):
        for i in range(self.n_in):
            self.add_input(f"i{i}", 1)
        for j, dep in enumerate(self.deps):
            self.add_output(f"o{j}", 1, depends_on=tuple(f"i{i}" for i in dep),
                            compute=self._compute(j, dep))
        if any(not dep for dep in self.deps):
            self.add_state("x", 1)           # state-only outputs: a block with memory

    @staticmethod
    def _compute(j, dep):
        def compute(t, ctx):
            total = 1.0 + j
            for i in dep:
                total += getattr(ctx, f"i{i}")
            getattr(ctx, f"o{j}")[...] = total
        return compute


@st.composite
def graphs(draw, cycle: str | None = None):
    """A random diagram description.

    cycle None: acyclic in feedthrough (every feedthrough hop climbs a random rank).
    cycle 'feedthrough': plus one cycle of L >= 1 blocks in which every hop is feedthrough.
    cycle 'broken': the same cycle with its closing hop made state-only (acyclic).
    Returns (blocks: name -> (n_in, deps), wires: {(dst block, input idx): (src block, out idx)},
    loop: list of (block, in idx, out idx) or None).
    """
    n_blocks = draw(st.integers(1, 7))
    n_loop = draw(st.integers(1, n_blocks)) if cycle else 0
    shapes = []
    for b in range(n_blocks):
        lo = 1 if b < n_loop else 0
        shapes.append((draw(st.integers(lo, 3)), draw(st.integers(lo, 3))))
    outputs = [(b, j) for b, (_, n_out) in enumerate(shapes) for j in range(n_out)]
    ranks = dict(zip(outputs, draw(st.permutations(range(len(outputs)))))) if outputs else {}
    loop = None
    if cycle:
        # block b in the loop reads its input 0 with its output 0: o0 of b drives i0 of b+1
        loop = [(b, 0, 0) for b in range(n_loop)]
        # order the loop's outputs by rank along the chain: only the closing hop goes down
        loop_ranks = sorted(ranks[(b, 0)] for b in range(n_loop))
        for b, r in zip(range(n_loop), loop_ranks):
            ranks[(b, 0)] = r
    wires = {}
    for b, (n_in, _) in enumerate(shapes):
        for i in range(n_in):
            if loop and i == 0 and b < n_loop:
                wires[(b, 0)] = ((b - 1) % n_loop, 0)
            elif outputs:
                wires[(b, i)] = outputs[draw(st.integers(0, len(outputs) - 1))]
    deps = [[() for _ in range(n_out)] for _, n_out in shapes]
    for b, (n_in, n_out) in enumerate(shapes):
        for j in range(n_out):
            allowed = [i for i in range(n_in) if (b, i) in wires and ranks[wires[(b, i)]] < ranks[(b, j)]]
            if loop and j == 0 and b < n_loop:
                allowed = [i for i in allowed if i != 0]
            chosen = draw(st.lists(st.sampled_from(allowed), unique=True)) if allowed else []
            if loop and j == 0 and b < n_loop:
                if b > 0 or cycle == "feedthrough":
                    chosen = [0] + chosen            # the loop hop b-1 -> b is feedthrough
                else:
                    chosen = []                      # closing hop: a state-only output
            deps[b][j] = tuple(sorted(chosen))
    blocks = {f"b{b}": (shapes[b][0], tuple(deps[b])) for b in range(n_blocks)}
    wires = {(f"b{db}", i): (f"b{sb}", j) for (db, i), (sb, j) in wires.items()}
    return blocks, wires, loop


def build_graph(blocks, wires):
    builder = DiagramBuilder(0.1)
    for name, (n_in, deps) in blocks.items():
        builder.add(name, Node(n_in=n_in, deps=deps))
    for (db, i), (sb, j) in wires.items():
        builder.connect(f"{sb}.o{j}", f"{db}.i{i}")
    return builder.build()


def expected_values(blocks, wires):
    """o_j = 1 + j + sum of the inputs it reads, evaluated recursively (independent of the
    scheduler)."""
    memo = {}

    def value(b, j):
        if (b, j) not in memo:
            _, deps = blocks[b]
            memo[(b, j)] = 1.0 + j + sum(value(*wires[(b, i)]) for i in deps[j])
        return memo[(b, j)]

    return {f"{b}.o{j}": value(b, j) for b, (_, deps) in blocks.items() for j in range(len(deps))}


def check_order(diagram, blocks, wires):
    position = {}
    for k, unit in enumerate(diagram.order):
        assert unit.own_compute and len(unit.ports) == 1
        position[(unit.block, unit.ports[0])] = k
    n_outputs = sum(len(deps) for _, deps in blocks.values())
    assert len(position) == n_outputs                 # every output scheduled exactly once
    for b, (_, deps) in blocks.items():
        for j, dep in enumerate(deps):
            for i in dep:
                sb, sj = wires[(b, i)]
                assert position[(sb, f"o{sj}")] < position[(b, f"o{j}")], \
                    f"{b}.o{j} reads {b}.i{i} driven by {sb}.o{sj}, scheduled later"


def check_values(diagram, blocks, wires):
    sim = Simulator(diagram)
    sim.step()
    for sig, value in expected_values(blocks, wires).items():
        assert sim.signal(sig)[0, 0] == value, sig


@SETTINGS
@given(graphs())
def test_schedule_puts_outputs_after_what_they_read(g):
    blocks, wires, _ = g
    # inputs without any output to drive them: not a buildable diagram
    assume(not any(n_in and not wires for n_in, _ in blocks.values()))
    d = build_graph(blocks, wires)
    check_order(d, blocks, wires)
    check_values(d, blocks, wires)


def parse_chain(message):
    match = re.search(r"\w+\.\w+(?: -> \w+\.\w+)+", message)
    assert match, message
    return [tuple(s.split(".")) for s in match.group().split(" -> ")]


@SETTINGS
@given(graphs(cycle="feedthrough"))
def test_feedthrough_cycle_is_an_algebraic_loop(g):
    blocks, wires, _ = g
    with pytest.raises(DiagramError) as info:
        build_graph(blocks, wires)
    err = info.value
    assert "algebraic loop" in err.message
    chain = parse_chain(err.message)
    # a.y -> b.u -> b.y -> ... -> a.y: starts and ends on the same output
    assert len(chain) >= 3 and len(chain) % 2 == 1
    assert chain[0] == chain[-1]
    assert (err.block, err.port) == chain[0]
    for k in range(0, len(chain) - 1, 2):
        (sb, so), (db, di), (ob, oo) = chain[k], chain[k + 1], chain[k + 2]
        assert so.startswith("o") and di.startswith("i") and oo.startswith("o")
        # a wire: output so of sb drives input di of db
        assert wires[(db, int(di[1:]))] == (sb, int(so[1:]))
        # feedthrough inside the block: oo reads di at the same tick
        assert db == ob
        assert int(di[1:]) in blocks[db][1][int(oo[1:])]
    # each output at most once in the cycle (a simple cycle)
    outs = chain[0:-1:2]
    assert len(set(outs)) == len(outs)


@SETTINGS
@given(graphs(cycle="broken"))
def test_cycle_through_state_only_output_is_no_loop(g):
    blocks, wires, loop = g
    d = build_graph(blocks, wires)                    # no DiagramError
    check_order(d, blocks, wires)
    check_values(d, blocks, wires)
    # the block closing the loop really has a state-only output there
    first = blocks["b0"]
    assert first[1][0] == ()
    assert "x" in d.blocks["b0"].states


def test_self_loop_is_reported():
    with pytest.raises(DiagramError, match=r"algebraic loop.*: a\.o0 -> a\.i0 -> a\.o0$"):
        build_graph({"a": (1, ((0,),))}, {("a", 0): ("a", 0)})


def test_generator_makes_cycles_and_nontrivial_graphs():
    """The strategies are not vacuous: examples have wires, feedthrough and loops of length > 1."""
    seen = {"long_loop": False, "feedthrough": False}

    @settings(max_examples=40, deadline=None, database=None)
    @given(graphs(cycle="feedthrough"))
    def probe(g):
        blocks, wires, loop = g
        if len(loop) > 2:
            seen["long_loop"] = True
        if any(any(len(d) > 1 for d in deps) for _, deps in blocks.values()):
            seen["feedthrough"] = True

    probe()
    assert all(seen.values()), seen


class Shared(Block):
    """y1 reads u, y2 does not, but both are filled by one outputs(): one scheduling unit."""

    def setup(self):
        self.add_input("u", 1)
        self.add_output("y1", 1, depends_on=("u",))
        self.add_output("y2", 1, depends_on=())
        self.add_state("x", 1)

    def outputs(self, t, ctx):
        np.copyto(ctx.y1, ctx.u)
        np.copyto(ctx.y2, ctx.x)


def test_loop_through_shared_outputs_is_explained():
    builder = DiagramBuilder(0.1)
    builder.add("a", Shared())
    builder.add("b", Shared())
    builder.connect("a.y2", "b.u")
    builder.connect("b.y2", "a.u")
    with pytest.raises(DiagramError) as info:
        builder.build()
    msg = info.value.message
    chain = parse_chain(msg)
    assert chain[0] == chain[-1] and len(chain) == 5
    assert "does not read" in msg and "own compute=" in msg
