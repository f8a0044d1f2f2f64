"""Cost of one plant step as an FMU from Python (fmpy) beside the native PumaPlant.update:
python benchmarks/bench_fmu.py [--json PATH]

Builds the FMI 2 and FMI 3 plant FMUs into a temporary folder, then times, in the same run:
  native     PumaPlant.update (RK4, 5 substeps, numpy), batch 1
  fmpy doStep                      the FMU's doStep alone
  fmpy set + doStep + get          one co-simulation step as a master does it (tau in, q/qd/qdd out)
and one scheme_b run (1 s of simulated time) with the native plant and with the FMU block.
Ratios are against the native update measured here, never against stored numbers.
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys
import tempfile
import time
import timeit

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from blocks.jung_hsia.arm.plant import PumaPlant  # noqa: E402
from blocks.core.block import Context  # noqa: E402
from blocks.core.simulator import Simulator  # noqa: E402
from blocks.jung_hsia.plant_fmu import export_plant_fmu  # noqa: E402
from blocks.io import load_diagram  # noqa: E402

DT = 0.005


def per_call_us(fn, min_time=0.5) -> float:
    """Best of 5 repeats of a batch of calls lasting about min_time / 5 s each."""
    timer = timeit.Timer(fn)
    number, used = timer.autorange()
    number = max(1, int(number * (min_time / 5) / max(used, 1e-9)))
    return min(timer.repeat(repeat=5, number=number)) / number * 1e6


def native_step():
    block = PumaPlant(q0=[0.1, -0.5, 0.3], qd0=[0.0, 0.0, 0.0])
    block._configure("plant")
    ctx = Context()
    ctx.x, ctx.tau, ctx.dt, ctx.batch = np.zeros((1, 9)), np.full((1, 3), 5.0), DT, 1
    block.reset(ctx)

    def step():
        ctx.x[0, :6] = (0.1, -0.5, 0.3, 0.0, 0.0, 0.0)  # same state every call
        block.update(0.0, ctx)

    return step


def fmu_steps(path: pathlib.Path, version: int):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = (FMU2Slave if version == 2 else FMU3Slave)(
        guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier="PumaPlant", instanceName="bench")
    slave.instantiate()
    if version == 2:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.setReal([vr[f"q0[{i}]"] for i in (1, 2, 3)], [0.1, -0.5, 0.3])
        tau = [vr[f"tau[{i}]"] for i in (1, 2, 3)]
        outs = [vr[f"{n}[{i}]"] for n in ("q", "qd", "qdd") for i in (1, 2, 3)]
        put, get = (lambda: slave.setReal(tau, [5.0, 5.0, 5.0])), (lambda: slave.getReal(outs))
    else:
        slave.enterInitializationMode(startTime=0.0)
        slave.setFloat64([vr["q0"]], [0.1, -0.5, 0.3])
        put = lambda: slave.setFloat64([vr["tau"]], [5.0, 5.0, 5.0])  # noqa: E731
        get = lambda: slave.getFloat64([vr["q"], vr["qd"], vr["qdd"]], nValues=9)  # noqa: E731
    slave.exitInitializationMode()
    clock = {"t": 0.0}

    def do_step():
        slave.doStep(clock["t"], DT)
        clock["t"] += DT

    def cycle():
        put()
        do_step()
        get()

    return do_step, cycle, slave


def diagram_runs(fmu2: pathlib.Path) -> dict[str, float]:
    """Wall time of 1 s of scheme_b (200 ticks), native plant and FMU plant, best of 3."""
    out = {}
    for label, path, overrides in (("native", "scheme_b.yaml", []),
                                   ("fmu", "scheme_b_fmu.yaml", [f"plant.path={fmu2}"])):
        diagram = load_diagram(ROOT / "diagrams" / path, overrides)
        sim = Simulator(diagram)
        best = float("inf")
        for _ in range(3):
            sim.reset()
            t0 = time.perf_counter()
            sim.run(1.0)
            best = min(best, time.perf_counter() - t0)
        out[label] = best / round(1.0 / diagram.T) * 1e6
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", help="also write the numbers to this JSON file")
    args = parser.parse_args(argv)
    import fmpy

    with tempfile.TemporaryDirectory() as tmp:
        paths = {v: export_plant_fmu(pathlib.Path(tmp) / f"PumaPlant{v}.fmu", fmi_version=v) for v in (2, 3)}
        results = {"native PumaPlant.update": per_call_us(native_step())}
        slaves = []
        for v in (2, 3):
            do_step, cycle, slave = fmu_steps(paths[v], v)
            slaves.append(slave)
            results[f"FMI {v} fmpy doStep"] = per_call_us(do_step)
            results[f"FMI {v} fmpy set + doStep + get"] = per_call_us(cycle)
        ticks = diagram_runs(paths[2])
        for slave in slaves:
            slave.terminate()
            slave.freeInstance()
    native = results["native PumaPlant.update"]
    print(f"numpy {np.__version__}, fmpy {fmpy.__version__}, python {sys.version.split()[0]}; "
          f"one plant step of {DT} s (RK4, 5 substeps)")
    for name, us in results.items():
        print(f"  {name:32s} {us:9.2f} us/step   {us / native:6.3f} x native")
    print(f"scheme_b, whole diagram per tick: native plant {ticks['native']:.1f} us, "
          f"FMU plant {ticks['fmu']:.1f} us ({ticks['fmu'] / ticks['native']:.3f} x)")
    if args.json:
        payload = {"us_per_step": results, "ratio_to_native": {k: v / native for k, v in results.items()},
                   "scheme_b_us_per_tick": ticks, "numpy": np.__version__, "fmpy": fmpy.__version__}
        pathlib.Path(args.json).write_text(json.dumps(payload, indent=2) + "\n")


if __name__ == "__main__":
    main()
