"""Build, run, save and plot a diagram from Python (no YAML).

A first-order plant 1/(s+1), discretised with ZOH at T = 10 ms, under proportional control.
Usage: python examples/closed_loop_python.py [OUT_DIR]
"""
import sys
from pathlib import Path

import control

from blocks import DiagramBuilder, Simulator
from blocks.library import Constant, Gain, LTISystem, Sum


def main(out: Path) -> None:
    b = DiagramBuilder(T=0.01, name="p_control")
    b.add("ref", Constant(value=[1.0]))
    b.add("err", Sum(signs="+-"))
    b.add("K", Gain(K=4.0))
    b.add("plant", LTISystem(sys=control.tf([1], [1, 1])))
    for src, dst in [("ref.y", "err.u1"), ("plant.y", "err.u2"), ("err.y", "K.u"), ("K.y", "plant.u")]:
        b.connect(src, dst)
    sim = Simulator(b.build())
    res = sim.run(duration=3.0)
    final = res.row("plant.y")[-1, 0]
    print(f"plant.y after 3 s: {final:.4f} (P control leaves 1/(1+K) = {1 / 5:.2f} of the error)")
    res.save(out / "p_control.npz")
    res.plot(["plant.y", "K.y"], out / "p_control.png")
    print(f"wrote {out}/p_control.npz and p_control.png")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("results/examples"))
