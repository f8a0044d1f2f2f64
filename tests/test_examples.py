"""The shipped examples run as a user would run them, and say what they claim."""
import runpy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from blocks import Results, Simulator, load_diagram

ROOT = Path(__file__).resolve().parents[1]


def test_closed_loop_example_runs_and_saves(tmp_path):
    out = subprocess.run([sys.executable, "examples/closed_loop_python.py", str(tmp_path)], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    res = Results.load(tmp_path / "p_control.npz")
    # P control of 1/(s+1) with K = 4 settles at K/(1+K)
    assert abs(res.row("plant.y")[-1, 0] - 0.8) < 1e-3
    assert (tmp_path / "p_control.png").stat().st_size > 1000


@pytest.mark.study
def test_batched_eta_sweep_matches_separate_runs(monkeypatch, capsys):
    """The example's batch of three η, each row against a separate, unbatched run of that η
    (the file's seed, which every batch row uses): equal to round-off, as the README states,
    and its printed E_p and choice of η are those of the separate runs."""
    from blocks.jung_hsia.experiments.metrics import tracking_metrics

    monkeypatch.chdir(ROOT)  # the example opens diagrams/ relative to the repository
    example = runpy.run_path("examples/eta_sweep_batched.py", run_name="__main__")
    printed = capsys.readouterr().out.splitlines()
    lines = [l for l in printed if l.startswith("eta =")]
    etas, batched = example["ETAS"], example["results"]
    assert len(lines) == len(etas) == batched.meta["batch"] == 3
    lone_ep = []
    for i, eta in enumerate(etas):
        lone = Simulator(load_diagram(ROOT / "diagrams" / "scheme_b.yaml", [f"nn.eta={eta}"])).run()
        assert lone.meta["batch"] == 1 and lone.meta["seeds"] == [batched.meta["seeds"][i]]
        # every recorded signal over the whole run: measured within 4.1e-15 of the signal's
        # scale (the batched kernels sum in another order)
        assert lone.names == batched.names
        for name in lone.names:
            scale = max(1.0, np.abs(lone[name]).max())
            np.testing.assert_allclose(batched[name][:, i], lone[name][:, 0], rtol=0,
                                       atol=1e-12 * scale, err_msg=f"eta {eta}: {name}")
        metrics = tracking_metrics(lone, 800, 1599)
        for key in ("Ep", "Ev", "Ec"):  # measured within 2.4e-14 (relative)
            np.testing.assert_allclose(example["metrics"][key][i], metrics[key][0], rtol=1e-12,
                                       err_msg=f"eta {eta}: {key}")
        assert lines[i].startswith(f"eta = {eta} ")
        printed_ep = float(lines[i].split("E_p =")[1].split()[0])
        np.testing.assert_allclose(printed_ep, metrics["Ep"][0], rtol=1e-7)  # printed to 8 digits
        lone_ep.append(metrics["Ep"][0])
    # the η runs differ (the rows are not one run copied), and the lowest is the one named
    assert len({round(e, 6) for e in lone_ep}) == 3
    assert printed[-1] == f"lowest E_p at eta = {etas[int(np.argmin(lone_ep))]}"
    # the paper's η is Scheme B's headline E_p, pinned there to rtol 1e-6 (other machines' numpy
    # may differ in the last bits): tests/experiments/test_headline_numbers.py
    np.testing.assert_allclose(lone_ep[etas.index(0.06)], 0.006252845611022085, rtol=1e-6)  # PINNED circle/B


def test_sampled_data_example_equals_the_exact_zoh_solution(capsys):
    """The hybrid example: the continuous plant under the discrete controller equals, at every
    tick, the loop run with python-control's exact ZOH discretisation of the plant."""
    example = runpy.run_path(str(ROOT / "examples" / "sampled_data.py"))
    diff = example["main"]()
    assert diff < 1e-9
    assert "max |run - exact ZOH|" in capsys.readouterr().out


@pytest.mark.study
@pytest.mark.slow
def test_the_two_fmu_example_runs_as_a_user_runs_it(tmp_path):
    """examples/two_fmu_cosim.py in a process of its own (FMI 3: fmpy only), its FMUs built into
    a folder given, its printed max |dq| within 1e-9 rad (its masters on the whole run, and
    libcosim's: tests/fmu/test_controller_fmu.py)."""
    import os
    import re

    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / "two_fmu_cosim.py"), str(tmp_path),
                           "--fmi", "3", "--steps", "100"], capture_output=True, text=True, env=env,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    found = re.search(r"fmpy, ordered master \(FMI 3\): max \|dq\| = (\S+) rad over 100 steps", proc.stdout)
    assert found and float(found.group(1)) <= 1e-9, proc.stdout
    assert "libcosim: skipped (libcosimpy 0.0.6 loads FMI 2.0 FMUs only" in proc.stdout
    assert sorted(p.name for p in tmp_path.glob("*.fmu")) == ["PumaPlant-fmi3.fmu",
                                                              "scheme_b_controller-fmi3.fmu"]
