"""Per-row parameters, of the library's blocks and of the study's robot blocks: each row equals
its configuration alone."""
import numpy as np
import pytest

import blocks
from blocks import Simulator

CT = "diagrams/ct_only.yaml"


@pytest.mark.study
def test_per_row_radius_payload_point_and_friction_equal_single_runs():
    rows = [dict(radius=0.15, point=[0, 0, 0.4318], coulomb=[5, 5, 5], kd=20.0),
            dict(radius=0.10, point=[0.1, 0, 0.3], coulomb=[5, 0, 2], kd=[15.0, 20.0, 25.0]),
            dict(radius=0.15, point=[0, 0, 0.4318], coulomb=0.0, kd=20.0)]
    per = lambda key: "{per_row: " + str([r[key] for r in rows]) + "}"  # noqa: E731
    d = blocks.load_diagram(CT, [f"traj.radius={per('radius')}", f"plant.payload_point={per('point')}",
                                 f"plant.coulomb={per('coulomb')}", f"ct.K_D={per('kd')}", "duration=0.5"])
    assert len(d.blocks["plant"].models) == 3 and len(d.blocks["traj"].trajectories) == 2
    batch = Simulator(d, batch=3).run(0.5)
    for i, r in enumerate(rows):
        alone = blocks.load_diagram(CT, [f"traj.radius={r['radius']}", f"plant.payload_point={r['point']}",
                                         f"plant.coulomb={r['coulomb']}", f"ct.K_D={r['kd']}", "duration=0.5"])
        solo = Simulator(alone).run(0.5)
        for sig in ("traj.x_d", "plant.q", "ct.tau"):
            np.testing.assert_allclose(batch[sig][:, i], solo[sig][:, 0], rtol=1e-12, atol=1e-12)
    # the rows really differ: another radius, another friction
    assert not np.allclose(batch["traj.x_d"][:, 0], batch["traj.x_d"][:, 1])
    assert not np.allclose(batch["plant.q"][:, 0], batch["plant.q"][:, 2])
    # where the width is fixed (the plant's three joints) a scalar broadcasts beside vectors,
    # as the README's friction example writes it
    d = blocks.load_diagram(CT, ["plant.coulomb={per_row: [5.0, [5, 5, 0], 0.0]}", "batch=3"])
    coulomb = sorted(tuple(m.coulomb) for _, m in d.blocks["plant"].models)
    assert coulomb == [(0, 0, 0), (5, 5, 0), (5, 5, 5)]
    assert len(Simulator(d).run(steps=5)) == 5


def test_per_row_gain_and_constant():
    from blocks.core import DiagramBuilder
    from blocks.library import Constant, Gain

    for K in ([2.0, -1.0], [[[1.0, 2.0], [0.0, 1.0]], [[0.5, 0.0], [3.0, -1.0]]]):
        b = DiagramBuilder(0.1)
        b.add("c", Constant(value={"per_row": [[1.0, 2.0], [3.0, -4.0]]}))
        b.add("g", Gain(K={"per_row": K}))
        b.connect("c.y", "g.u")
        y = Simulator(b.build(), batch=2).run(steps=2)["g.y"][-1]
        u = np.array([[1.0, 2.0], [3.0, -4.0]])
        expect = [np.dot(np.atleast_2d(k), u[i]) if np.ndim(k) else k * u[i] for i, k in enumerate(K)]
        np.testing.assert_allclose(y, np.array(expect).reshape(2, -1), rtol=1e-15)


LIBRARY = """
T: 0.01
blocks:
  step: {type: Step, params: {time: 0.05, before: 0.0, after: [1.0, 2.0]}}
  sine: {type: Sine, params: {amplitude: 2.0, frequency: 1.0, phase: 0.0, offset: 0.0}}
  sat: {type: Saturation, params: {lower: -1.0, upper: 1.0}}
  delay: {type: UnitDelay, params: {initial: 0.0}}
  integ: {type: Integrator, params: {method: trapezoidal, initial: 0.0}}
  diff: {type: Differencer, params: {initial: [0.0, 0.0]}}
  lti: {type: LTISystem, params: {A: [[0, 1], [-4, -0.4]], B: [0, 1], C: [1, 0], method: tustin,
                                  x0: [0.0, 0.0]}}
wires:
  - sine.y -> sat.u
  - sat.y -> delay.u
  - sat.y -> integ.u
  - step.y -> diff.u
  - sat.y -> lti.u
"""

LIBRARY_ROWS = {  # block.param: one value per row (the batch has 3 rows)
    "step.time": [0.05, 0.02, 0.1], "step.before": [0.0, [1.0, -1.0], 0.5], "step.after": [[1, 2], 3.0, [0, 4]],
    "sine.amplitude": [2.0, 0.5, 3.0], "sine.frequency": [1.0, 3.0, 2.0], "sine.phase": [0.0, 1.0, -0.5],
    "sine.offset": [0.0, 0.3, -0.2], "sat.lower": [-1.0, -0.2, -2.0], "sat.upper": [1.0, 0.1, 0.5],
    "delay.initial": [0.0, 4.0, -1.0], "integ.initial": [0.0, 2.5, -3.0],
    "diff.initial": [[0.0, 0.0], [1.0, 2.0], 0.5], "lti.x0": [[0.0, 0.0], [1.0, -1.0], 0.5],
}


def test_per_row_library_parameters_equal_single_runs():
    from blocks.io import diagram_from_text

    per_row = [f"{k}={{per_row: {v}}}" for k, v in LIBRARY_ROWS.items()]
    batch = Simulator(diagram_from_text(LIBRARY, per_row), batch=3).run(steps=30)
    for i in range(3):
        alone = Simulator(diagram_from_text(LIBRARY, [f"{k}={v[i]}" for k, v in LIBRARY_ROWS.items()])).run(steps=30)
        for sig in batch.names:
            np.testing.assert_allclose(batch[sig][:, i], alone[sig][:, 0], rtol=1e-13, atol=1e-13, err_msg=sig)
    for sig in ("step.y", "sat.y", "delay.y", "integ.y", "diff.y", "lti.y"):  # the rows really differ
        assert not np.allclose(batch[sig][:, 0], batch[sig][:, 1]), sig


def test_per_row_values_of_the_wrong_length_name_block_parameter_and_line(tmp_path):
    from blocks.core import DiagramError
    import pytest

    path = tmp_path / "lib.yaml"
    path.write_text(LIBRARY.replace("time: 0.05", "time: {per_row: [0.05, 0.1]}") + "batch: 3\n")
    with pytest.raises(DiagramError, match=r"lib.yaml:4:.*block 'step', parameter 'time': has 2 per-row "
                                           r"values but the batch has 3 rows"):
        Simulator(blocks.load_diagram(path))
    with pytest.raises(DiagramError, match=r"--set sine.phase=.*'sine', parameter 'phase': has 2 per-row"):
        Simulator(blocks.load_diagram(path, ["step.time=0.05", "sine.phase={per_row: [0, 1]}"]))
    # LTISystem matrices are one for the whole batch: refused where they are written
    bad = LIBRARY.replace("A: [[0, 1], [-4, -0.4]]", "A: {per_row: [[[0, 1], [-4, -0.4]], [[0, 1], [-1, 0]]]}")
    path.write_text(bad)
    with pytest.raises(DiagramError, match=r"lib.yaml:10:.*'lti', parameter 'A': takes one value for the "
                                           r"whole batch"):
        blocks.load_diagram(path)


def test_per_row_values_that_give_rows_different_widths_are_refused(tmp_path):
    """A per-row item's size sets the port width: a scalar beside a vector would give its row
    a width that row's values alone do not have. (Where the width is fixed, a scalar still
    broadcasts: the study's plant, test_per_row_radius_payload_point_and_friction...)"""
    from blocks.core import DiagramError
    from blocks.io import diagram_from_text
    import pytest

    path = tmp_path / "lib.yaml"
    path.write_text("T: 0.01\nbatch: 2\nblocks:\n"
                    "  c: {type: Constant, params: {value: {per_row: [[1, 2], 3]}}}\n")
    with pytest.raises(DiagramError, match=r"lib.yaml:4:.*block 'c', parameter 'value': per-row "
                                           r"values set the output width.*widths \[2, 1\]"):
        Simulator(blocks.load_diagram(path))
    with pytest.raises(DiagramError, match=r"'step', parameter 'before': per-row values set the "
                                           r"output width"):
        Simulator(diagram_from_text("T: 0.01\nbatch: 2\nblocks:\n"
                                    "  step: {type: Step, params: {before: {per_row: [0, [1, 2]]}}}\n"))



def test_a_wrong_count_of_width_setting_values_is_a_count_error(tmp_path):
    """Three per-row values for a batch of two are a count error, wherever they are written
    (YAML, --set, Python), even where those three would also give rows different widths or
    another parameter gives another count: the rows that should not be there say nothing."""
    from blocks.core import DiagramBuilder, DiagramError
    from blocks.core.params import PerRow
    from blocks.library import Constant, Saturation, Sine, Step
    import pytest

    count = r"has 3 per-row values but the batch has 2 rows"
    path = tmp_path / "lib.yaml"
    path.write_text("T: 0.01\nbatch: 2\nblocks:\n"
                    "  c: {type: Constant, params: {value: 1.0}}\n"
                    "  sine: {type: Sine}\n"
                    "  step:\n    type: Step\n    params:\n      before: {per_row: [0, 1]}\n"
                    "      after: {per_row: [[1, 2], [1, 2], 3]}\n")
    with pytest.raises(DiagramError, match=rf"lib.yaml:10:.*block 'step', parameter 'after': {count}"):
        blocks.load_diagram(path)
    with pytest.raises(DiagramError, match=rf"--set c.value=.*block 'c', parameter 'value': {count}"):
        blocks.load_diagram(path, ["step.after=1.0", "c.value={per_row: [[1, 2], [1, 2], 3]}"])
    with pytest.raises(DiagramError, match=rf"--set sine.amplitude=.*'amplitude': {count}"):
        blocks.load_diagram(path, ["step.after=1.0", "sine.amplitude={per_row: [1, 2, 3]}",
                                   "sine.frequency={per_row: [1, 2]}"])
    for block, param in ((Constant(value=PerRow([[1, 2], [3, 4], 5])), "value"),
                         (Sine(amplitude=PerRow([1, 2, 3]), phase=PerRow([0, 1])), "amplitude"),
                         (Step(after=PerRow([[1, 2], 3, 4])), "after"),
                         (Saturation(lower=PerRow([-1, -2, -3]), upper=PerRow([1, 2])), "lower")):
        with pytest.raises(DiagramError, match=count) as found:
            DiagramBuilder(0.01, batch=2).add("x", block)
        assert (found.value.block, found.value.param) == ("x", param)
    # the right count with rows of different widths is still the width error
    with pytest.raises(DiagramError, match=r"'value': per-row values set the output width"):
        DiagramBuilder(0.01, batch=3).add("x", Constant(value=PerRow([[1, 2], [3, 4], 5])))

B = "diagrams/scheme_b.yaml"
NN_ROWS = {"nn.K_P": [100.0, 80.0, [100, 120, 90]], "nn.K_D": [20.0, [15, 20, 25], 18.0],
           "nn.input_scale": [1.0, 0.5, [1, 1, 1, 0.5, 0.5, 0.5, 0.1, 0.1, 0.1]]}


@pytest.mark.study
def test_per_row_nn_gains_and_input_scale_equal_single_runs():
    """NNPrefilter's K_P, K_D (the J of eq. 17 it assumes) and input scale per row: each row
    equals its configuration alone (numpy engine; tests/codegen checks compiled against it)."""
    per_row = [f"{k}={{per_row: {v}}}" for k, v in NN_ROWS.items()]
    batch = Simulator(blocks.load_diagram(B, per_row), batch=3, seed=[0, 1, 2]).run(steps=120, progress=False)
    for i in range(3):
        alone = blocks.load_diagram(B, [f"{k}={v[i]}" for k, v in NN_ROWS.items()])
        solo = Simulator(alone, seed=i).run(steps=120, progress=False)
        for sig in ("nn.phi_p", "nn.phi_d", "plant.q"):
            np.testing.assert_allclose(batch[sig][:, i], solo[sig][:, 0], rtol=1e-12, atol=1e-12)
    assert not np.allclose(batch["nn.phi_p"][:, 0], batch["nn.phi_p"][:, 1])


@pytest.mark.study
def test_sweep_over_the_nn_gains_batches_them_and_equals_single_runs():
    """`blocks sweep --grid nn.K_P=... --grid nn.K_D=...`: the gains are per-row axes, so the
    four configurations run as one batch of four rows, each equal to its lone run."""
    from blocks.sweep import make_plan, run_plan
    from blocks.sweep.axes import parse_grid_option

    short = ["duration=0.3"]
    plan = make_plan(B, grid=[parse_grid_option(g) for g in ("nn.K_P=80,100", "nn.K_D=15,20")],
                     overrides=short, engine="compiled")
    assert plan.per_row == {"nn.K_P": True, "nn.K_D": True} and [len(c.configs) for c in plan.chunks] == [4]
    table = run_plan(plan, None, progress=False).table
    assert sorted(zip(table["nn.K_P"], table["nn.K_D"])) == [(80, 15), (80, 20), (100, 15), (100, 20)]
    for row in table:
        solo = blocks.simulate(blocks.load_diagram(B, short + [f"nn.K_P={row['nn.K_P']}", f"nn.K_D={row['nn.K_D']}"]),
                               engine="compiled", progress=False)
        error = np.linalg.norm(solo["traj.q_d"][-1, 0] - solo["plant.q"][-1, 0])
        np.testing.assert_allclose(row["final_error"], error, rtol=1e-12)
    assert len(set(table["final_error"])) == 4  # the gains do change the run


@pytest.mark.study
def test_per_row_plant_start_state_equals_single_runs():
    from blocks.jung_hsia.arm import PumaPlant
    from blocks.core import build
    from blocks.library import Constant

    q0 = [[0.0, 0.5, -1.0], [0.2, 0.8, -3.0]]
    qd0 = [[0.0, 0.0, 0.0], [0.5, -0.2, 0.1]]

    def run(q0, qd0, batch):
        d = build(0.005, {"tau": Constant(value=[5.0, 20.0, 2.0]), "plant": PumaPlant(q0=q0, qd0=qd0)},
                  ["tau.y -> plant.tau"])
        return Simulator(d, batch=batch).run(steps=20)["plant.q"]

    batch = run({"per_row": q0}, {"per_row": qd0}, 2)
    for i in range(2):
        np.testing.assert_allclose(batch[:, i], run(q0[i], qd0[i], 1)[:, 0], rtol=1e-13, atol=1e-13)
    np.testing.assert_array_equal(batch[0], q0)


@pytest.mark.study
def test_per_row_joint_trajectories_equal_single_runs():
    from blocks.jung_hsia.arm import JointQuinticTrajectory, JointSineTrajectory
    from blocks.core import build

    rows = {"sine": dict(amplitude=[0.2, [0.1, 0.3, 0.2]], frequency=[0.25, 1.0], phase=[0.0, 0.5]),
            "quintic": dict(q1=[[0.5, 0.5, -2.5], [0.0, 1.0, -2.0]], duration=[0.05, 0.08])}

    def run(pick, batch):
        d = build(0.005, {"sine": JointSineTrajectory(**{k: pick(v) for k, v in rows["sine"].items()}),
                          "quintic": JointQuinticTrajectory(**{k: pick(v) for k, v in rows["quintic"].items()})}, [])
        return Simulator(d, batch=batch).run(steps=25)

    batch = run(lambda v: {"per_row": v}, 2)
    for i in range(2):
        alone = run(lambda v: v[i], 1)
        for sig in ("sine.q_d", "sine.qdd_d", "quintic.q_d", "quintic.x_d"):
            np.testing.assert_array_equal(batch[sig][:, i], alone[sig][:, 0], err_msg=sig)
    assert not np.allclose(batch["sine.q_d"][:, 0], batch["sine.q_d"][:, 1])
    assert not np.allclose(batch["quintic.q_d"][:, 0], batch["quintic.q_d"][:, 1])
