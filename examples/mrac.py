"""python-control's MRAC example as a blocks diagram of the same python-control objects.

A first-order plant, a reference model and the MIT-rule adaptive law (an nlsys), as
python-control objects and as the same objects in a blocks diagram, all continuous; shared by
the tests and benchmarks/bench_hybrid.py.

    python examples/mrac.py     # prints the run's agreement with input_output_response
"""
import control as ct
import numpy as np

from blocks.core import DiagramBuilder
from blocks.library import Constant, LTISystem, Mux, NonlinearSystem, Sine

A, B = -1.0, 0.5     # plant dx/dt = A x + B u
AM, BM = -2.0, 2.0   # reference model dxm/dt = AM xm + BM r
GAMMA = 1.0          # adaptation gain


def systems():
    """(plant, reference model, adaptive controller) as python-control systems."""
    plant = ct.ss(A, B, 1, 0, inputs="u", outputs="x", states="x", name="plant")
    model = ct.ss(AM, BM, 1, 0, inputs="r", outputs="xm", states="xm", name="ref_model")

    def law(t, xc, uc, params):
        # MIT rule: dkr/dt = -γ r e, dkx/dt = γ x e, with e = x - xm
        r, xm, x = uc
        e = x - xm
        return [-params["gam"] * r * e, params["gam"] * x * e]

    def control_out(t, xc, uc, params):
        r, xm, x = uc
        kr, kx = xc
        return [kr * r - kx * x]

    controller = ct.nlsys(law, control_out, inputs=("r", "xm", "x"), outputs="u",
                          states=("kr", "kx"), params={"gam": GAMMA}, name="control", dt=0)
    return plant, model, controller


def closed_loop():
    """python-control's interconnect of the three: input r, outputs (x, xm, u)."""
    plant, model, controller = systems()
    return ct.interconnect([plant, model, controller],
                           connections=[["plant.u", "control.u"], ["control.xm", "ref_model.xm"],
                                        ["control.x", "plant.x"]],
                           inplist=[["control.r", "ref_model.r"]], inputs="r", outlist=["plant.x", "ref_model.xm", "control.u"],
                           outputs=["x", "xm", "u"])


def diagram(T, solver, *, reference="constant", params=None, batch=1):
    """The same loop as a blocks diagram of the same python-control objects: r is 1 (constant)
    or sin(t) ("sine")."""
    plant, model, controller = systems()
    b = DiagramBuilder(T, solver=solver, batch=batch)
    b.add("r", Constant(value=1.0) if reference == "constant" else Sine(frequency=1 / (2 * np.pi)))
    b.add("plant", LTISystem(sys=plant, method="continuous"))
    b.add("model", LTISystem(sys=model, method="continuous"))
    b.add("inputs", Mux(widths=[1, 1, 1]))
    b.add("control", NonlinearSystem(sys=controller, **({"params": params} if params else {})))
    for wire in ("r.y -> model.u", "r.y -> inputs.u1", "model.y -> inputs.u2",
                 "plant.y -> inputs.u3", "inputs.y -> control.u", "control.y -> plant.u"):
        src, dst = (s.strip() for s in wire.split("->"))
        b.connect(src, dst)
    b.record("plant.y", "model.y", "control.y", "control.x")
    return b.build()


if __name__ == "__main__":
    from blocks.core import Simulator

    T, n, tight = 0.1, 200, {"rtol": 1e-10, "atol": 1e-12}
    t = np.arange(n) * T
    ref = ct.input_output_response(closed_loop(), t, np.ones_like(t), solve_ivp_method="RK45",
                                   solve_ivp_kwargs=tight)
    res = Simulator(diagram(T, {"method": "RK45", **tight})).run(steps=n)
    diff = np.abs(res.row("plant.y")[:, 0] - ref.outputs[0]).max()
    print(f"MRAC over {n * T:g} s: max |blocks - input_output_response| of x = {diff:.2e}")
