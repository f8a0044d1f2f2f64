"""The README's headline numbers under regression: every number it states about the paper's
runs is recomputed by the session's reproduction and pinned to rtol 1e-6, so a change that
moves one (or makes it twice as bad) fails here and must update the README with it."""
from __future__ import annotations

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
    ("composite", "CT"): {"Ep": 227.15029925383612},
    ("composite", "A"): {"Ep": 0.05444089618049191},
    ("composite", "B"): {"Ep": 0.028601844593247716},
    ("composite", "C"): {"Ep": 0.0582651150499694},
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


def table_row(text: str, title: str, label: str) -> list[str]:
    section = text[text.index(title):]
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells[0] == label:
            return cells[1:]
    raise AssertionError(f"no row {label} after {title!r}")


@pytest.mark.slow
def test_the_readme_states_what_the_runs_give(reproduction, documentation):
    """The README's rounded numbers are the pinned runs' numbers, rounded."""
    readme = documentation
    m = reproduction[1]
    title = "Table 1 (circle"
    for key, label in (("Ep", "E_p"), ("Ev", "E_v"), ("Ec", "E_c")):
        row = table_row(readme, title, label)
        assert row[0] == f"{m['circle']['CT'][key]:.4g}"
        assert row[1] == f"{m['circle']['A'][key]:.4g}"
        assert row[3] == f"{m['circle']['B'][key]:.4g}"
        assert row[5] == "diverged at t ≈ 5.1 s ‡"  # its range: test_chaotic_scheme_c_...
    comp = m["composite"]
    assert (f"CT {comp['CT']['Ep']:.4g}; A {comp['A']['Ep']:.4g}" in readme
            and f"B {comp['B']['Ep']:.3g} (paper" in readme and f"C {comp['C']['Ep']:.4g} (paper" in readme)
    lit = m["literal"]
    assert (f"(t = {lit['A']['diverged_at']:g} s and {lit['B']['diverged_at']:g} s)" in readme
            and f"Scheme C by t = {lit['C']['diverged_at']:g} s" in readme)
    frozen = m["frozen_after_cycle_1"]
    assert (f"it is {frozen['A']['Ep']:.3g} (A)" in readme and f"and {frozen['B']['Ep']:.3g} (B)" in readme)
    assert re.search(rf"E_p is {m['circle']['A']['Ep']:.3g} \(A\) and {m['circle']['B']['Ep']:.2g} \(B\)", readme)
    assert f"to {m['eps_ddot_differenced']['B']['Ep']:.2g}".replace("e-06", "e-6") in readme
