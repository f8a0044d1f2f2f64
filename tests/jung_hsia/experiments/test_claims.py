"""The paper's claims, tested (issue 19): the torque compensator's runs, the bias-only ablations,
the fair comparison (every scheme and path at its own best η by one rule) and the whole loop's
η edge, pinned as the README states them.

Tolerances: the non-chaotic runs (A, B, the torque compensator) to rtol 1e-6, as the other
headline numbers, except Scheme B with its biases alone (rtol 1e-5: on an AMD EPYC with AVX2
it came out 1.8e-6 from the value pinned on an earlier machine; this run amplifies the last-bit
differences of the CPU's vectorised maths more than the others); a best η to rtol 1e-12 (it is a grid value the rule
picks; np.logspace's last bit depends on the CPU's power function); Scheme C is
chaotic at its larger η (the CPU's last bits decide which seeds survive, see the README's ‡),
so its entries are ranges around what was measured."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from blocks.jung_hsia.experiments import fair

ROOT = Path(__file__).resolve().parents[3]
RTOL = 1e-6
RTOL_OF = {("bias_only", "B"): 1e-5}

RUNS = {  # (group, label) -> E_p, seed 0, the diagram's η
    ("circle", "torque"): 0.0027339196852300676,
    ("composite", "torque"): 0.010538416149936024,
    ("frozen_after_cycle_1", "torque"): 13.13159350302605,
    ("bias_only", "A"): 0.013322239978603333,
    ("bias_only", "B"): 0.005974352405598019,
    ("bias_only", "torque"): 0.0027339196859361642,
}

FAIR = {  # (path, scheme) -> (best η, E_p median, E_p max) over seeds 0-9
    ("circle", "A"): (0.03162277660168379, 0.003738851664471311, 0.00586277260219874),
    ("circle", "B"): (0.1778279410038923, 0.0029511617937241813, 0.0029511617937263276),
    ("circle", "torque"): (0.5623413251903491, 0.002733919685231471, 0.0027339196852325873),
    ("composite", "A"): (0.01778279410038923, 0.029064156445134787, 0.029064156445146847),
    ("composite", "B"): (0.056234132519034905, 0.025339372538761132, 0.027456504411575582),
    ("composite", "torque"): (0.31622776601683794, 0.010538416149936095, 0.010538416149936869),
}


@pytest.mark.slow
@pytest.mark.parametrize("group, label", list(RUNS), ids=[f"{g}/{l}" for g, l in RUNS])
def test_torque_and_ablation_runs(reproduction, group, label):
    got = reproduction[1][group][label]
    assert "diverged_at" not in got, got.get("message")
    assert got["Ep"] == pytest.approx(RUNS[(group, label)], rel=RTOL_OF.get((group, label), RTOL))


@pytest.mark.slow
def test_fair_comparison_has_the_fields_the_issue_names(reproduction):
    table = reproduction[1]["fair_comparison"]
    assert sorted(table) == ["circle", "composite"]
    for path in table:
        assert sorted(table[path]) == sorted(fair.FAIR_SCHEMES)
        for scheme, e in table[path].items():
            for key in ("best_eta", "Ep_median", "Ep_min", "Ep_max", "Ev_median", "Ec_median", "seeds_diverged"):
                assert key in e, (path, scheme, key)
            assert e["seeds"] == 10 and e["seeds_diverged"] == 0  # the rule: no seed diverging
            assert e["Ep_min"] <= e["Ep_median"] <= e["Ep_max"]


@pytest.mark.slow
@pytest.mark.parametrize("path, scheme", list(FAIR), ids=[f"{p}/{s}" for p, s in FAIR])
def test_fair_comparison_numbers(reproduction, path, scheme):
    e = reproduction[1]["fair_comparison"][path][scheme]
    best, median, worst = FAIR[(path, scheme)]
    assert e["best_eta"] == pytest.approx(best, rel=1e-12)
    assert e["Ep_median"] == pytest.approx(median, rel=RTOL)
    assert e["Ep_max"] == pytest.approx(worst, rel=RTOL)


@pytest.mark.slow
def test_fair_comparison_scheme_c_within_ranges(reproduction):
    """Chaotic: measured best η 0.0316 (circle) and 0.0178 (composite) with E_p medians 0.0172
    and 0.0302; ranges of a grid step in η and ×1.5 in E_p."""
    table = reproduction[1]["fair_comparison"]
    for path, eta, ep in (("circle", 0.0316, 0.0172), ("composite", 0.0178, 0.0302)):
        e = table[path]["C"]
        assert eta / 1.8 <= e["best_eta"] <= eta * 1.8, (path, e)
        assert ep / 1.5 <= e["Ep_median"] <= ep * 1.5, (path, e)


@pytest.mark.slow
def test_the_claims_as_the_readme_states_them(reproduction, documentation):
    """Prefilter better than torque compensation: not at any η on either path; B better than A:
    at the paper's η and at the best η, on both paths. The README's table is the run's (Scheme
    C's row, chaotic, is checked by the ranges of test_fair_comparison_scheme_c_within_ranges,
    which hold its README values)."""
    table = reproduction[1]["fair_comparison"]
    for path in fair.FAIR_PATHS:
        t = table[path]
        assert t["torque"]["Ep_median"] < min(t[s]["Ep_median"] for s in "ABC")
        assert t["torque"]["Ep_median"] < min(t[s]["at_paper_eta"]["Ep_median"] for s in "AB")
        assert t["B"]["Ep_median"] < t["A"]["Ep_median"]
        assert t["B"]["at_paper_eta"]["Ep_median"] < t["A"]["at_paper_eta"]["Ep_median"]
    text = (reproduction[0] / "diagnostics.md").read_text()
    assert "## Fair comparison: every scheme at its own best η" in text
    assert text.count("Section III): at each one's best η it does not hold") == 4
    assert text.count("Section VI): at each one's best η it holds") == 2
    readme = documentation
    for path in fair.FAIR_PATHS:
        for s in ("A", "B", "torque"):  # C's row is chaotic: its ranges are above
            e = table[path][s]
            p = e.get("at_paper_eta")
            at_paper = "–" if p is None else f"{p['Ep_median']:.4g} (η = {p['eta']:g})"
            assert (f"| {path} | {s} | {e['best_eta']:.3g} | {e['Ep_median']:.4g} | {e['Ep_min']:.4g}–"
                    f"{e['Ep_max']:.4g} | {e['Ev_median']:.4g} | {e['Ec_median']:.4g} | {at_paper} |") in readme, (path, s)
        assert f"| {path} | C ‡ |" in readme, path  # its numbers: the ranges above


@pytest.mark.slow
def test_whole_loop_eta_edge(reproduction, documentation):
    """The residual form's whole-loop edge (0.214, from the grid around the simple model's 0.93)
    is within 1.5× of the measured 0.2385, decided by the start-up transient (no orbit above the
    bracket); the literal form's period map grows at every η tried, so there is no figure."""
    out = reproduction[0]
    for name in ("scheme_b", "scheme_a"):
        e = json.loads((out / "analysis" / name / "analysis.json").read_text())["eta_limit"]
        res, lit = e["residual"], e["literal"]
        assert res["predicted_whole_loop"] == pytest.approx(0.21400668772696596, rel=RTOL)
        assert res["whole_loop"]["decided_by"] == "no orbit"
        assert 1 / 1.5 <= res["predicted_whole_loop"] / res["measured"] <= 1.5
        assert res["whole_loop"]["states"] == 270
        assert lit["predicted_whole_loop"] is None
        assert all(r["diverged"] or r["radius"] > 1.1 for r in lit["whole_loop"]["radius"])
        etas = [r["eta"] for r in lit["whole_loop"]["radius"]]
        assert (min(etas), max(etas)) == (pytest.approx(2.76e-7, rel=1e-3), pytest.approx(1.13e-3, rel=1e-3))
        # "the period map contracts at every η that has an orbit (0.02-0.03 at η = 0.165)"
        radii = {round(r["eta"], 3): r for r in res["whole_loop"]["radius"]}
        assert all(r["diverged"] or r["radius"] < 0.05 for r in radii.values())
        assert 0.015 <= radii[0.165]["radius"] <= 0.04
        # "above it the first period already leaves the limits, at t ≈ 0.1-0.5 s"
        above = [c for c in res["candidates"] if c["eta"] > res["bracket"][1]]
        assert above and all(c["diverged_at"] is not None and c["diverged_at"] < 0.6 for c in above)
    assert "From the whole loop" in (out / "diagnostics.md").read_text()
    readme = documentation
    assert "| residual | 0.214 | 0.165, 0.278 | no orbit | 0.24 |" in readme


@pytest.mark.slow
def test_the_readme_states_the_ablations(reproduction, documentation):
    m = reproduction[1]
    b, on = m["bias_only"], m["circle"]
    readme = documentation
    assert f"A: E_p {b['A']['Ep']:.3g} ({on['A']['Ep']:.3g} with the full network)" in readme
    assert f"B: {b['B']['Ep']:.3g} ({on['B']['Ep']:.3g}: the biases alone do slightly better)" in readme
    assert f"torque compensator: {b['torque']['Ep']:.4g}, the same as the full network to 7 digits" in readme
    assert abs(b["torque"]["Ep"] / on["torque"]["Ep"] - 1) < 1e-6
    assert f"Frozen after cycle 1, the torque compensator gives {m['frozen_after_cycle_1']['torque']['Ep']:.3g}" in readme


def _entry(ep, eta, paper=None):
    e = {"best_eta": eta, "Ep_median": ep, "Ep_min": ep, "Ep_max": ep, "Ev_median": 1.0,
         "Ec_median": 0.1, "seeds_diverged": 0}
    if paper is not None:
        e["at_paper_eta"] = {"eta": paper[0], "Ep_median": paper[1], "seeds_diverged": paper[2]}
    return e


def test_claims_say_what_the_numbers_say_either_way():
    """The sentences follow the numbers: here the prefilters win at their best η, A beats B at
    the paper's η, and an entry with every seed diverging cannot be judged."""
    path = {"A": _entry(0.001, 0.03, (0.006, 0.002, 0)), "B": _entry(0.002, 0.1, (0.06, 0.003, 0)),
            "C": _entry(None, None, (0.05, None, 10)), "torque": _entry(0.005, 0.5)}
    path["C"]["seeds_diverged"] = None
    lines = fair.claims({"circle": path, "composite": path})
    a_vs_torque, b_vs_torque, b_vs_a = lines[:3]
    assert "at each one's best η it holds (E_p 0.001 at η = 0.03 against 0.005 at η = 0.5)" in a_vs_torque
    assert "at the paper's η = 0.006 it holds (E_p 0.002 against" in a_vs_torque
    assert "at each one's best η it holds" in b_vs_torque
    assert "Section VI): at each one's best η it does not hold" in b_vs_a
    assert "at the paper's η it does not hold (B 0.003, A 0.002)" in b_vs_a
    md = fair.markdown({"circle": path, "composite": path})
    assert "| circle | C | – | – | –––" not in md
    assert "(η = 0.05, 10 of 10 seeds diverged)" in md
