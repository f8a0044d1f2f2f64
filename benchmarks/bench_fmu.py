"""FMUs against the native code, side by side in one run:
python benchmarks/bench_fmu.py [--json PATH] [--part plant|closed-loop|all] [--steps N] [--repeat N]

The plant (--part plant): one plant step as an FMU from Python (fmpy) beside the native
PumaPlant.update. Builds the FMI 2 and FMI 3 plant FMUs into a temporary folder, then times:
  native     PumaPlant.update (RK4, 5 substeps, numpy), batch 1
  fmpy doStep                      the FMU's doStep alone
  fmpy set + doStep + get          one co-simulation step as a master does it (tau in, q/qd/qdd out)
and one scheme_b run (1 s of simulated time) with the native plant and with the FMU block.
Ratios are against the native update measured here, never against stored numbers.

The closed loop (--part closed-loop): the whole Scheme B loop (diagrams/scheme_b.yaml) exported
with `blocks export-c` and as an FMI 2 FMU (`blocks export-fmu diagram`), µs per sample over
--steps samples (best of --repeat) of
  compiled engine               blocks' own run (Simulator, engine compiled, native tick loop)
  C program alone               the generated program from a C main (built as the engine builds
                                its kernels: CFLAGS and -march=native where the compiler takes it)
  FMU doStep from C             fmi2DoStep of T from a C harness that dlopens the FMU (the FMU is
                                built portably, without -march=native, as it ships)
  FMU doStep from fmpy          fmpy's FMU2Slave.doStep of T
with their ratio to the compiled engine (goals: the C program within 1.2x, the FMU from C within
1.5x), and the largest difference of plant.q between the C program and the engine.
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


# ------------------------------------------------------------------ the closed Scheme B loop
PROGRAM_HARNESS = r"""#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "scheme_b.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* argv: samples, repeats; prints the best us per sample, then plant.q of the last sample */
int main(int argc, char **argv)
{
    static scheme_b_model m;
    long steps = argc > 1 ? atol(argv[1]) : 1600, repeats = argc > 2 ? atol(argv[2]) : 5, r, k;
    double best = 1e300;
    for (r = 0; r < repeats; ++r) {
        double t0 = now(), t;
        scheme_b_init(&m);
        for (k = 1; k < steps; ++k)
            if (scheme_b_step(&m)) { fprintf(stderr, "diverged at tick %ld\n", m.tick); return 1; }
        t = now() - t0;
        if (t < best) best = t;
    }
    printf("%.6f\n", best / (double)steps * 1e6);
    for (k = 0; k < 3; ++k) printf("%.17g\n", m.signals[SCHEME_B_PLANT_Q + k]);
    return 0;
}
"""

FMU_HARNESS = r"""#define _POSIX_C_SOURCE 199309L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "fmi2Functions.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env; (void)name; (void)status; (void)category;
    fprintf(stderr, "%s\n", message);
}

#define BIND(type, name) type *name = (type *)dlsym(lib, #name); if (!name) return 2

/* argv: the FMU's binary, its guid, T, samples, repeats; prints the best us per doStep */
int main(int argc, char **argv)
{
    void *lib = argc > 5 ? dlopen(argv[1], RTLD_NOW | RTLD_LOCAL) : NULL;
    double T, best = 1e300;
    long steps, repeats, r, k;
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    if (!lib) return 2;
    {
        BIND(fmi2InstantiateTYPE, fmi2Instantiate);
        BIND(fmi2SetupExperimentTYPE, fmi2SetupExperiment);
        BIND(fmi2EnterInitializationModeTYPE, fmi2EnterInitializationMode);
        BIND(fmi2ExitInitializationModeTYPE, fmi2ExitInitializationMode);
        BIND(fmi2DoStepTYPE, fmi2DoStep);
        BIND(fmi2FreeInstanceTYPE, fmi2FreeInstance);
        T = atof(argv[3]); steps = atol(argv[4]); repeats = atol(argv[5]);
        for (r = 0; r < repeats; ++r) {
            fmi2Component c = fmi2Instantiate("bench", fmi2CoSimulation, argv[2], "", &callbacks,
                                              fmi2False, fmi2False);
            double t0, t;
            if (!c || fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK ||
                fmi2EnterInitializationMode(c) != fmi2OK || fmi2ExitInitializationMode(c) != fmi2OK)
                return 3;
            t0 = now();
            for (k = 1; k < steps; ++k)
                if (fmi2DoStep(c, (double)(k - 1) * T, T, fmi2True) != fmi2OK) return 4;
            t = now() - t0;
            if (t < best) best = t;
            fmi2FreeInstance(c);
        }
    }
    printf("%.6f\n", best / (double)(steps - 1) * 1e6);
    return 0;
}
"""


def _cc(args: list[str], cwd: pathlib.Path) -> None:
    import subprocess

    proc = subprocess.run(args, cwd=cwd, capture_output=True, text=True)
    if proc.returncode:
        raise SystemExit(f"bench_fmu: {' '.join(args[:3])}...: {proc.stderr[:2000]}")


def _run(args: list[str]) -> list[str]:
    import subprocess

    return subprocess.run(args, capture_output=True, text=True, check=True).stdout.split()


def closed_loop_part(steps: int, repeat: int) -> dict:
    """The closed Scheme B loop: compiled engine, C program, FMU from C and from fmpy (µs per
    sample); printed, and returned for the JSON."""
    import zipfile

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from blocks.codegen.build import CFLAGS, compiler, host_tuning
    from blocks.codegen.export_c import c_program
    from blocks.fmu.build import fmi_headers
    from blocks.fmu.diagram import export_diagram_fmu

    diagram = load_diagram(ROOT / "diagrams" / "scheme_b.yaml")
    sim = Simulator(diagram, engine="compiled")
    if sim.meta.get("tick_loop") != "native":
        raise SystemExit("bench_fmu: the compiled engine's native tick loop is not available here")
    sim.run(steps=10, progress=False)  # untimed: first-call costs
    engine = float("inf")
    for _ in range(repeat):
        sim.reset()
        t0 = time.perf_counter()
        results = sim.run(steps=steps, progress=False)
        engine = min(engine, time.perf_counter() - t0)
    engine_us = engine / steps * 1e6
    q_engine = results["plant.q"][-1, 0]

    cc = list(compiler())
    flags = [f for f in CFLAGS if f not in ("-shared", "-fPIC", "-Werror")]
    tuning = list(host_tuning(tuple(cc))[0])
    with tempfile.TemporaryDirectory() as tmp:
        folder = pathlib.Path(tmp)
        program = c_program(diagram)
        program.write(folder / "c")
        (folder / "c" / "bench.c").write_text(PROGRAM_HARNESS)
        _cc([*cc, *flags, *tuning, "-o", "bench", "bench.c", *program.units, "-lm"], folder / "c")
        out = _run([str(folder / "c" / "bench"), str(steps), str(repeat)])
        program_us, q_program = float(out[0]), np.array([float(v) for v in out[1:4]])

        fmu = export_diagram_fmu(diagram, folder / "scheme_b.fmu", fmi_version=2)
        md = read_model_description(str(fmu))
        with zipfile.ZipFile(fmu) as z:
            z.extractall(folder / "fmu")
        binary = next((folder / "fmu" / "binaries").glob("*/scheme_b.*"))
        (folder / "fmu_bench.c").write_text(FMU_HARNESS)
        _cc([*cc, "-std=c99", "-O2", "-I", str(fmi_headers()), "-o", "fmu_bench", "fmu_bench.c",
             "-ldl"], folder)
        fmu_c_us = float(_run([str(folder / "fmu_bench"), str(binary), md.guid, repr(diagram.T),
                               str(steps), str(repeat)])[0])

        unzipped = extract(str(fmu))
        best = float("inf")
        for _ in range(repeat):  # a new slave each time: freeInstance unloads its library
            slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="scheme_b",
                              instanceName="bench")
            slave.instantiate()
            slave.setupExperiment(startTime=0.0)
            slave.enterInitializationMode()
            slave.exitInitializationMode()
            t0 = time.perf_counter()
            for k in range(1, steps):
                slave.doStep((k - 1) * diagram.T, diagram.T)
            best = min(best, time.perf_counter() - t0)
            slave.terminate()
            slave.freeInstance()
        fmpy_us = best / (steps - 1) * 1e6
    figures = {"compiled engine": engine_us, "C program alone": program_us,
               "FMU doStep from C": fmu_c_us, "FMU doStep from fmpy": fmpy_us}
    goals = {"C program alone": 1.2, "FMU doStep from C": 1.5}
    difference = float(np.max(np.abs(q_program - q_engine)))
    print(f"scheme_b closed loop, {steps} samples of {diagram.T} s, best of {repeat} "
          f"(program built with {' '.join(tuning) or 'no host tuning'}):")
    for name, us in figures.items():
        goal = f"   goal <= {goals[name]}x" if name in goals else ""
        print(f"  {name:24s} {us:8.2f} us/sample  {us / engine_us:6.3f} x engine{goal}")
    print(f"  plant.q at the last sample: C program - engine = {difference:.3g} rad")
    return {"us_per_sample": figures, "ratio_to_engine": {k: v / engine_us for k, v in figures.items()},
            "goals": goals, "samples": steps, "program_minus_engine_q": difference,
            "program_tuning": tuning}



def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", help="also write the numbers to this JSON file")
    parser.add_argument("--part", choices=("plant", "closed-loop", "all"), default="all",
                        help="what to time (default all)")
    parser.add_argument("--steps", type=int, default=1600, help="closed loop: samples per run (default 1600)")
    parser.add_argument("--repeat", type=int, default=5, help="closed loop: best of N runs (default 5)")
    args = parser.parse_args(argv)
    payload = {}
    if args.part in ("plant", "all"):
        payload.update(plant_part())
    if args.part in ("closed-loop", "all"):
        payload["closed_loop"] = closed_loop_part(args.steps, args.repeat)
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(payload, indent=2) + "\n")


def plant_part() -> dict:
    """The plant FMU's figures (printed), as the JSON holds them."""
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
    return {"us_per_step": results, "ratio_to_native": {k: v / native for k, v in results.items()},
            "scheme_b_us_per_tick": ticks, "numpy": np.__version__, "fmpy": fmpy.__version__}


if __name__ == "__main__":
    main()
