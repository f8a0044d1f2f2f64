"""The paper's diagrams give the CT law's gains once (a shared parameter, `params:` of
scheme_a.yaml, which the others extend): the NN's J (eq. 17) and the CT law (eq. 3) always
have the same K_P and K_D, and one override changes both."""
from pathlib import Path

import numpy as np
import pytest

from blocks.io import load_diagram

ROOT = Path(__file__).resolve().parents[2]
SCHEMES = ["scheme_a", "scheme_b", "scheme_c", "scheme_c_direct", "scheme_b_eps_ddot_differenced",
           "composite_scheme_a", "composite_scheme_b", "composite_scheme_c"]


@pytest.mark.parametrize("name", SCHEMES)
def test_the_nn_and_the_ct_law_have_the_papers_gains(name):
    d = load_diagram(ROOT / "diagrams" / f"{name}.yaml")
    for block in ("nn", "ct"):
        assert d.blocks[block].K_P == 100.0 and d.blocks[block].K_D == 20.0


def test_one_override_sets_both_and_a_block_override_still_sets_one():
    d = load_diagram(ROOT / "diagrams" / "scheme_b.yaml", ["K_P=64", "K_D=16"])
    assert (d.blocks["nn"].K_P, d.blocks["ct"].K_P) == (64.0, 64.0)
    assert (d.blocks["nn"].K_D, d.blocks["ct"].K_D) == (16.0, 16.0)
    d = load_diagram(ROOT / "diagrams" / "scheme_b.yaml", ["ct.K_P=64"])
    assert (d.blocks["nn"].K_P, d.blocks["ct"].K_P) == (100.0, 64.0)


def test_a_per_row_shared_gain_reaches_both_blocks():
    d = load_diagram(ROOT / "diagrams" / "scheme_a.yaml",
                     ["batch=2", "K_P={per_row: [100, 64]}", "K_D={per_row: [20, 16]}"])
    for block in ("nn", "ct"):
        np.testing.assert_array_equal(list(d.blocks[block].K_P), [100.0, 64.0])
