"""CT loop linearisations: batched central differences against control.linearize; torque hold."""
from pathlib import Path

import control
import numpy as np
import pytest

import blocks
from blocks.jung_hsia.analysis import arm_loop

DIAGRAMS = Path(__file__).resolve().parents[3] / "diagrams"


def test_batched_jacobians_equal_control_linearize_of_the_exported_loop():
    d = blocks.load_diagram(DIAGRAMS / "scheme_b.yaml")
    parts = arm_loop.find_loop(d)
    assert (parts.ct, parts.plant, parts.trajectory) == ("ct", "plant", "traj")
    t, refs = arm_loop.trajectory_points(d, parts, 8)
    loop = arm_loop.loop_diagram(d, parts)
    J = arm_loop.loop_jacobians(loop, refs)
    sys = blocks.to_control(loop)
    for i in (1, 3, 6):
        lin = control.linearize(sys, refs[i], refs[i])
        np.testing.assert_allclose(J[i], lin.A, atol=1e-4)
    assert np.abs(J[1][:6, :6] - np.eye(6)).max() > 1e-3   # not the identity


def test_loop_is_stable_along_the_path_with_the_paper_payload():
    d = blocks.load_diagram(DIAGRAMS / "ct_only.yaml")
    parts = arm_loop.find_loop(d)
    path = arm_loop.along_path(d, parts, n_points=64)
    assert (~path["non_smooth"]).sum() == 60          # the README's numbers
    assert path["max_spectral_radius"] == pytest.approx(0.9837, abs=1e-4)
    sweep = arm_loop.payload_sweep(d, parts, [0.0, 10.0, 40.0], n_points=16)
    assert sweep["spectral_radius"][2] > sweep["spectral_radius"][1]   # heavier: slower
    assert sweep["first_unstable_mass"] is None


def test_torque_hold_gap_shrinks_with_T():
    d = blocks.load_diagram(DIAGRAMS / "ct_only.yaml")
    parts = arm_loop.find_loop(d)
    res = arm_loop.hold_effect(d, parts, 1.0, [100.0] * 3, [20.0] * 3)
    gaps = [r["matrix_gap"] for r in res["rows"]]
    # O(T²) per step: each halving of T divides the gap by about 4
    assert 3.5 < gaps[0] / gaps[1] < 4.5 and 3.5 < gaps[1] / gaps[2] < 4.5
