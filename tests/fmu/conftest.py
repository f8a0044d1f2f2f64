"""FMUs built once per test session into a temporary folder (never committed), and the native
plant they are compared with."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from blocks.core.block import Context
from blocks.fmu.lti import export_lti_fmu

LTI_MATRICES = ([[0.9, 0.1], [0.0, 0.8]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.5]])
LTI_DT = 0.01  # s


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("fmus")


@pytest.fixture(scope="session")
def plant_fmus(fmu_dir, study):
    """{2: path, 3: path} of the study's PumaPlant FMU with the block's default parameters."""
    from blocks.jung_hsia.plant_fmu import export_plant_fmu  # the study's: only where it is used

    return {v: export_plant_fmu(fmu_dir / f"PumaPlant-fmi{v}.fmu", fmi_version=v) for v in (2, 3)}


@pytest.fixture(scope="session")
def plant_me_fmus(fmu_dir, study):
    """{2: path, 3: path} of the model-exchange PumaPlant FMU (``kind="me"``), default parameters."""
    from blocks.jung_hsia.plant_fmu import export_plant_fmu

    return {v: export_plant_fmu(fmu_dir / f"PumaPlant-me-fmi{v}.fmu", fmi_version=v, kind="me")
            for v in (2, 3)}


@pytest.fixture(scope="session")
def plant_both_fmus(fmu_dir, study):
    """{2: path, 3: path} of the PumaPlant FMU with both interfaces (``kind="both"``)."""
    from blocks.jung_hsia.plant_fmu import export_plant_fmu

    return {v: export_plant_fmu(fmu_dir / f"PumaPlant-both-fmi{v}.fmu", fmi_version=v, kind="both")
            for v in (2, 3)}


@pytest.fixture(scope="session")
def lti_system():
    import control

    return control.ss(*LTI_MATRICES, LTI_DT)


@pytest.fixture(scope="session")
def lti_fmus(fmu_dir, lti_system):
    return {v: export_lti_fmu(lti_system, fmu_dir / f"LTI-fmi{v}.fmu", fmi_version=v) for v in (2, 3)}


GAIN_D = [[2.0, -1.0]]  # a pure gain: no state, two inputs, one output
GAIN_DT = 0.01  # s


@pytest.fixture(scope="session")
def gain_fmus(fmu_dir):
    import control

    system = control.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), GAIN_D, GAIN_DT)
    return {v: export_lti_fmu(system, fmu_dir / f"Gain-fmi{v}.fmu", fmi_version=v) for v in (2, 3)}


def native_plant_run(taus, dt=0.005, **params):
    """x (q, q̇, q̈) before each of the steps under the torques ``taus`` (N, 3), computed by
    blocks.jung_hsia.arm.plant.PumaPlant.update itself; returns (N + 1, 9)."""
    params.setdefault("q0", [0.0, 0.0, 0.0])
    params.setdefault("qd0", [0.0, 0.0, 0.0])
    from blocks.jung_hsia.arm.plant import PumaPlant

    block = PumaPlant(**params)
    block._configure("plant")
    ctx = Context()
    ctx.x, ctx.tau, ctx.dt, ctx.batch = np.zeros((1, 9)), np.zeros((1, 3)), dt, 1
    block.reset(ctx)
    out = [ctx.x[0].copy()]
    with np.errstate(all="ignore"):
        for tau in taus:
            ctx.tau[0] = tau
            block.update(0.0, ctx)
            out.append(ctx.x[0].copy())
    return np.array(out)


DIAGRAMS = Path(__file__).resolve().parents[1] / "diagrams"  # the toolkit tests' diagrams


def _diagram_fmus(fmu_dir, path, name, overrides=(), versions=(2, 3), **options):
    import blocks
    from blocks.fmu.diagram import export_diagram_fmu

    diagram = blocks.load_diagram(path, overrides=list(overrides))
    return {v: export_diagram_fmu(diagram, fmu_dir / f"{name}-fmi{v}.fmu", fmi_version=v, **options)
            for v in versions}


@pytest.fixture(scope="session")
def loop_fmus(fmu_dir):
    """{2: path, 3: path}: tests/diagrams/first_order_loop.yaml as an FMU (no inputs)."""
    return _diagram_fmus(fmu_dir, DIAGRAMS / "first_order_loop.yaml", "first_order_loop")


@pytest.fixture(scope="session")
def inport_fmus(fmu_dir):
    """{2: path, 3: path}: tests/diagrams/inport_loop.yaml as an FMU (input r, outputs e.y, y.y)."""
    return _diagram_fmus(fmu_dir, DIAGRAMS / "inport_loop.yaml", "inport_loop")


SAMPLED_DATA = DIAGRAMS.parent.parent / "diagrams" / "sampled_data.yaml"
RK4 = ("solver.method=rk4",)  # the compiled engine's integration, which the program carries


@pytest.fixture(scope="session")
def hybrid_fmus(fmu_dir):
    """{2: path, 3: path}: diagrams/sampled_data.yaml with rk4 (a continuous plant integrated
    between ticks under a discrete controller) as a co-simulation FMU."""
    return _diagram_fmus(fmu_dir, SAMPLED_DATA, "sampled_data", RK4)


@pytest.fixture(scope="session")
def hybrid_me_fmus(fmu_dir):
    """{2: path, 3: path}: the same diagram as a model-exchange FMU (``kind="me"``: the
    importer integrates the plant, the ticks are time events)."""
    return _diagram_fmus(fmu_dir, SAMPLED_DATA, "sampled_data_me", RK4, kind="me")


@pytest.fixture(scope="session")
def closed_loop_fmus(fmu_dir, study):
    """{2: path, 3: path}: the whole Scheme B loop (diagrams/scheme_b.yaml) as an FMU."""
    return _diagram_fmus(fmu_dir, DIAGRAMS.parent.parent / "diagrams" / "scheme_b.yaml", "scheme_b")


@pytest.fixture(scope="session")
def me_fmus(fmu_dir):
    """(model, FMI version) -> the model-exchange test FMUs (me_fmus.py), built once."""
    from me_fmus import build_me_fmus

    return build_me_fmus(fmu_dir)


CONTROLLER = DIAGRAMS.parent.parent / "diagrams" / "scheme_b_controller.yaml"


@pytest.fixture(scope="session")
def controller_fmus(fmu_dir, study):
    """{2: path, 3: path}: Scheme B's controller (diagrams/scheme_b_controller.yaml) as an FMU:
    inputs q, qd, qdd, outputs tau, q_d, qd_d."""
    return _diagram_fmus(fmu_dir, CONTROLLER, "scheme_b_controller")


@pytest.fixture(scope="session")
def controller_delayed_fmus(fmu_dir, study):
    """{2: path}: the same controller exported with delay_outputs (for libcosim, FMI 2 only)."""
    return _diagram_fmus(fmu_dir, CONTROLLER, "scheme_b_controller_delayed", versions=(2,),
                         delay_outputs=True)
