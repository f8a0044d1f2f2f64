"""The reproduction's analysis/ folder (issue 6): blocks analyze of Schemes B and A, and the
η edges cited in diagnostics.md."""
import json

import pytest


@pytest.mark.slow
def test_reproduction_has_the_analyses_and_cites_the_eta_edges(reproduction):
    out, _ = reproduction
    text = (out / "diagnostics.md").read_text()
    assert "η edges of the learning loop" in text
    for name, eta in (("scheme_b", 0.06), ("scheme_a", 0.006)):
        folder = out / "analysis" / name
        data = json.loads((folder / "analysis.json").read_text())
        e = data["eta_limit"]
        assert e["diagram_eta"] == eta
        # the paper's η lies between the literal edge and the residual edge, measured and predicted
        assert eta < e["residual"]["measured"]
        assert e["literal"]["predicted"] < eta < e["residual"]["predicted"]
        assert e["residual"]["bisection_steps"] >= 6
        assert f"| {name} | {eta:g} | {e['residual']['predicted']:.4g} | {e['residual']['measured']:.4g} |" in text
        if name == "scheme_b":      # the README's numbers (the bracket is 4 % wide)
            assert e["residual"]["measured"] == pytest.approx(0.24, rel=0.03)
            assert e["literal"]["measured"] == pytest.approx(1.9e-4, rel=0.03)
            assert e["literal"]["bisection_steps"] >= 6
        elif e["literal"]["measured"] is None:  # the README: on one machine Scheme A's literal
            tried = e["literal"]["candidates"]   # form leaves the limits at every η: no edge
            assert len(tried) >= 7 and all(c["diverged_at"] is not None for c in tried)
            # "within 0.1 s above about 1e-4 and after 0.5-6 s below": ranges of 1.5 and 1.2x
            for c in tried:
                if c["eta"] > 1.2e-4:
                    assert c["diverged_at"] <= 0.15, c
                elif c["eta"] < 8e-5:
                    assert 0.4 <= c["diverged_at"] <= 7.2, c
            assert "No measured edge (–) for scheme_a (literal)" in text
        else:                                   # and on another a window up to 7.2e-5 survives
            assert e["literal"]["measured"] == pytest.approx(7.2e-5, rel=0.03)
            assert e["literal"]["bisection_steps"] >= 6
        for png in ("eigenvalues", "error_step", "error_bode", "torque_hold", "arm_loop_path",
                    "payload", "eta_limit"):
            assert (folder / f"{png}.png").stat().st_size > 5000
