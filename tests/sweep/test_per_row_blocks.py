"""Per-row physical quantities in the robot blocks: each row equals its configuration alone."""
import numpy as np

import blocks
from blocks import Simulator

CT = "diagrams/ct_only.yaml"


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
