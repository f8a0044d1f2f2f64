"""The README's headline numbers under regression: every number it states about the paper's
runs is recomputed by the session's reproduction and pinned to rtol 1e-6, so a change that
moves one (or makes it twice as bad) fails here and must update the README with it."""
from __future__ import annotations

import itertools
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
RTOL = 1e-6

# (group, label) -> measures, from `blocks reproduce` (seed 0, the paper's η)
PINNED = {
    ("circle", "CT"): {"Ep": 61.911406467505486, "Ev": 20.163819889811652, "Ec": 20.6225831260772},
    ("circle", "A"): {"Ep": 0.010531386896748169, "Ev": 0.4432405574471148, "Ec": 0.0020425041052758086},
    ("circle", "B"): {"Ep": 0.006252845611022085, "Ev": 0.2641111783629738, "Ec": 0.0006147513495374419},
    ("composite", "CT"): {"Ep": 227.15029925383612, "Ev": 32.47825345023207, "Ec": 78.73103526344171},
    ("composite", "A"): {"Ep": 0.05444089618049191, "Ev": 1.4646240247295588, "Ec": 0.008442476692621157},
    ("composite", "B"): {"Ep": 0.028601844593247716, "Ev": 0.6723313968944178, "Ec": 0.0032142531106747613},
    ("composite", "C"): {"Ep": 0.0582651150499694, "Ev": 9.168100548229445, "Ec": 0.021676361300334925},
    ("literal", "A"): {"diverged_at": 0.02},
    ("literal", "B"): {"diverged_at": 0.015},
    ("literal", "C"): {"diverged_at": 0.23},
    ("frozen_after_cycle_1", "A"): {"Ep": 145.90645552389225},
    ("frozen_after_cycle_1", "B"): {"Ep": 12.868490614147259},
    ("eps_ddot_differenced", "B"): {"Ep": 9.645909916866988e-06},
    ("eps_ddot_differenced", "B_literal"): {"diverged_at": 0.015},
}


@pytest.mark.slow
@pytest.mark.parametrize("group, label", list(PINNED), ids=[f"{g}/{l}" for g, l in PINNED])
def test_headline_number(reproduction, group, label):
    got = reproduction[1][group][label]
    for key, value in PINNED[(group, label)].items():
        assert key in got, (group, label, got.get("message"))
        assert got[key] == pytest.approx(value, rel=RTOL), (group, label, key)
    if "diverged_at" not in PINNED[(group, label)]:
        assert "diverged_at" not in got


@pytest.mark.slow
def test_chaotic_scheme_c_within_the_readmes_ranges(reproduction):
    """Scheme C at the paper's η is chaotic: the CPU's last bits (numpy's SIMD tanh and trig)
    decide its divergence times and which seeds survive, so the README states what two
    machines gave and these are ranges around both, not pins."""
    m = reproduction[1]
    # ‡: diverged at t ≈ 5.1 s (5.075 and 5.205 s measured), ±0.3 s
    assert abs(m["circle"]["C"]["diverged_at"] - 5.1) <= 0.3
    assert 4.0 <= m["frozen_after_cycle_1"]["C"]["diverged_at"] < 8.0  # in the measured cycle
    seeds = m["scheme_C_seeds"]
    assert sorted(seeds) == [str(s) for s in range(10)]  # the README's "10 seeds" and "4 η"
    assert len(m["scheme_C_eta"]) == 4
    diverged = [v["diverged_at"] for v in seeds.values() if "diverged_at" in v]
    converged = [v["Ep"] for v in seeds.values() if "diverged_at" not in v]
    # "most of seeds 0-9 (8 on one machine, 7 on another) ... mostly in the second cycle"
    assert 6 <= len(diverged) <= 9
    assert sum(t >= 4.0 for t in diverged) > len(diverged) / 2
    # "the others converge with E_p ≈ 0.01 (0.0086-0.0107)", 20-30 % beyond
    assert all(0.007 <= ep <= 0.014 for ep in converged)
    # "At η = 0.02 it converges with E_p ≈ 0.02-0.03 (seed 0: 0.027 and 0.021)"
    assert 0.015 <= m["scheme_C_eta"]["0.02"]["Ep"] <= 0.035
    for scheme in "ABC":  # the η sweeps' "3 × 105 configurations": 21 η × 5 seeds
        sweep = reproduction[1]["eta_sweep"][scheme]
        assert (sweep["etas"], sweep["seeds"]) == (21, 5)


def table_rows(text: str, title: str, label: str) -> list[list[str]]:
    """The cells of row ``label`` in every copy of the table that follows ``title`` (the README's
    and the docs'), so that a stale copy fails as well as the first."""
    rows = []
    for start in [m.start() for m in re.finditer(re.escape(title), text)]:
        lines = text[start:].splitlines()[1:]
        first = next(i for i, line in enumerate(lines) if line.startswith("|"))
        table = itertools.takewhile(lambda line: line.startswith("|"), lines[first:])
        cells = [[c.strip() for c in line.strip().strip("|").split("|")] for line in table]
        found = [row[1:] for row in cells if row[0] == label]
        assert found, f"no row {label} in the table after {title!r}"
        rows.append(found[0])
    assert rows, f"no table after {title!r}"
    return rows


def _paper(value) -> str:
    return "–" if value is None else f"{value:g}"


@pytest.mark.slow
def test_the_readme_states_what_the_runs_give(reproduction, documentation):
    """The README's and the docs' rounded numbers are the pinned runs' numbers, rounded, in
    every copy of Tables 1 and 2; the paper's columns are paper.py's."""
    from blocks.jung_hsia.experiments import paper

    readme = documentation
    m = reproduction[1]
    for title, group, theirs, copies in (("Table 1 (circle", "circle", paper.TABLE1, 2),
                                         ("Table 2 (composite", "composite", paper.TABLE2, 1)):
        ours = m[group]
        for key, label in (("Ep", "E_p"), ("Ev", "E_v"), ("Ec", "E_c")):
            rows = table_rows(readme, title, label)
            assert len(rows) == copies, (title, label, len(rows))  # README and docs, or docs alone
            for row in rows:
                assert row[0] == f"{ours['CT'][key]:.4g}", (title, label)
                assert row[1] == f"{ours['A'][key]:.4g}", (title, label)
                assert row[3] == f"{ours['B'][key]:.4g}", (title, label)
                if group == "circle":
                    assert row[5] == "diverged at t ≈ 5.1 s ‡"  # its range: test_chaotic_scheme_c_...
                else:
                    assert row[5] == f"{ours['C'][key]:.4g}", (title, label)
                assert row[2::2] == [_paper(theirs[s].get(key)) for s in "ABC"], (title, label)
    lit = m["literal"]
    assert (f"(t = {lit['A']['diverged_at']:g} s and {lit['B']['diverged_at']:g} s)" in readme
            and f"Scheme C by t = {lit['C']['diverged_at']:g} s" in readme)
    frozen = m["frozen_after_cycle_1"]
    assert (f"it is {frozen['A']['Ep']:.3g} (A)" in readme and f"and {frozen['B']['Ep']:.3g} (B)" in readme)
    assert re.search(rf"E_p is {m['circle']['A']['Ep']:.3g} \(A\) and {m['circle']['B']['Ep']:.2g} \(B\)", readme)
    assert f"to {m['eps_ddot_differenced']['B']['Ep']:.2g}".replace("e-06", "e-6") in readme
