"""The DC motor's PI speed loop analysed from Python at analysis points.

    python examples/dc_motor_pi.py [OUT]        # report.md, analysis.json, Bode/Nyquist/step PNGs

`blocks.to_control(d, loop="motor.u")` is the loop transfer at the motor's voltage input, the
loop opened there (signed so that `control.feedback(L, 1)` closes it); python-control gives
its margins. It equals C(z)·P(z) built by hand from the PI gains and the ZOH motor. At t = 0.12 s
the supply is saturated and the loop gain there is zero. The same analysis as the CLI's
`blocks analyze examples/dc_motor_pi.yaml --loop motor.u --io ref.y:motor.y` is written to OUT
(default results/dc_motor_pi/analysis).
"""
import sys
import warnings
from pathlib import Path

import control
import numpy as np

import blocks
from blocks.analysis.analyze import analyze
from blocks.analysis.figures import bode
from blocks.analysis.points import loop_analysis
from blocks.analysis.report import write

HERE = Path(__file__).resolve().parent
DIAGRAM = HERE / "dc_motor_pi.yaml"
README_FIGURE = HERE / "figures" / "dc_motor_bode.png"


def by_hand(d):
    """C(z)·P(z) from the diagram's parameters, with python-control alone."""
    T = d.T
    motor = d.blocks["motor"]
    P = control.c2d(control.tf(motor.num, motor.den), T, method="zoh")
    C = d.blocks["kp"].K + d.blocks["ki"].K * T / 2 * control.tf([1.0, 1.0], [1.0, -1.0], T)
    return C * P


def readme_figure(path=README_FIGURE):
    """The README's Bode plot of the loop at motor.u (small, and the same at every run)."""
    d = blocks.load_diagram(DIAGRAM)
    return bode(loop_analysis(d, "motor.u"), "DC motor PI loop: L at motor.u", Path(path),
                size=(5.6, 4.0), dpi=80)


def main(out: Path) -> None:
    warnings.simplefilter("ignore", UserWarning)   # stability_margins' frd notice
    d = blocks.load_diagram(DIAGRAM)
    L = blocks.to_control(d, loop="motor.u")
    CP = by_hand(d)
    w = np.geomspace(0.01, 300.0, 50)
    z = np.exp(1j * w * d.T)
    gap = np.max(np.abs(np.ravel(L(z)) - np.ravel(CP(z))) / np.abs(np.ravel(CP(z))))
    print(f"loop at motor.u: {L.nstates} states; against C(z)P(z) by hand: max relative gap {gap:.1e}")
    gm, pm, _, w_gm, w_pm, _ = control.stability_margins(L)
    print(f"gain margin {gm:.4g} ({20 * np.log10(gm):.3g} dB) at {w_gm:.4g} rad/s, "
          f"phase margin {pm:.4g} deg at {w_pm:.4g} rad/s")
    G = blocks.to_control(d, inputs=["ref.y"], outputs=["motor.y"])
    info = control.step_info(G)
    print(f"ref -> speed: settling {info['SettlingTime']:.3g} s, overshoot {info['Overshoot']:.3g} %")
    wn, zeta, _ = control.damp(control.feedback(L, 1), doprint=False)
    print("closed-loop poles: " + ", ".join(f"wn = {a:.4g} rad/s, zeta = {b:.3g}" for a, b in
                                           sorted(set(zip(wn.round(9), zeta.round(9))))))
    saturated = loop_analysis(d, "motor.u", at=0.12)
    print(f"at t = 0.12 s the supply is {saturated['nonlinear'][0]['state']}: loop gain "
          f"{'zero' if saturated['zero_gain'] else 'not zero'}")
    result = analyze(d, loop="motor.u", io=[("ref.y", "motor.y"), ("ref.y", "err.y")])
    files = write(result, out)
    print(f"wrote {', '.join(f.name for f in files)} to {out}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("results/dc_motor_pi/analysis"))
