"""Pick computed-torque gains for a wanted ω_n and ζ, and check them with `blocks analyze`.

    python examples/error_dynamics_gains.py [WN ZETA [OUT]]     (default 20 rad/s, 0.7)

Eq. 5, ε̈ + K_D ε̇ + K_P ε = 0, has ω_n = √K_P and ζ = K_D / (2√K_P), so K_P = ω_n², K_D = 2ζω_n.
The script runs `blocks analyze` on ct_only.yaml with those gains and prints what it reports.
"""
import json
import sys
import tempfile
from pathlib import Path

from blocks.jung_hsia.analysis.error_dynamics import gains_for
from blocks.cli import main

ROOT = Path(__file__).resolve().parents[1]

wn = float(sys.argv[1]) if len(sys.argv) > 1 else 20.0
zeta = float(sys.argv[2]) if len(sys.argv) > 2 else 0.7
out = Path(sys.argv[3]) if len(sys.argv) > 3 else Path(tempfile.mkdtemp()) / "analysis"
K_P, K_D = gains_for(wn, zeta)
print(f"wanted: wn = {wn:g} rad/s, zeta = {zeta:g}  ->  K_P = {K_P:g} 1/s^2, K_D = {K_D:g} 1/s")
code = main(["analyze", str(ROOT / "diagrams/ct_only.yaml"), "--set", f"ct.K_P={K_P!r}",
             "--set", f"ct.K_D={K_D!r}", "--out", str(out)])
if code:
    sys.exit(code)
e = json.loads((out / "analysis.json").read_text())["error_dynamics"]
poles = ", ".join(f"{re:.6g}{im:+.6g}j" for re, im in e["poles_s"])
print(f"blocks analyze: wn = {e['wn']:.6g} rad/s, zeta = {e['zeta']:.6g}, poles s = {poles}, "
      f"settling time = {e['settling_time']:.4g} s, overshoot = {e['overshoot']:.4g} %")
