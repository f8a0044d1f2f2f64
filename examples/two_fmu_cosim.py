"""The paper's Scheme B loop as two FMUs, co-simulated by masters that are not blocks.

The controller (trajectory, NN prefilter, CT law: diagrams/scheme_b_controller.yaml) and the
PUMA plant are exported as two co-simulation FMUs and connected at the sample time T:

- by fmpy, in an ordered master: at each tick k, set q_k (q, q̇, q̈) on the controller, get
  tau_k (the controller computes it again from those inputs: its outputs depend on them, FMI's
  direct feedthrough), set tau_k on the plant, step both;
- by libcosim (libcosimpy, FMI 2 only), whose masters read an FMU's outputs after its step and
  set its inputs before the next one, so it never sees the controller's direct feedthrough. The
  controller is exported with ``--delay-outputs`` (its outputs after a step are those of the
  step's tick, computed from the inputs set for it) and each FMU gets its own execution (one
  slave each), the two stepped in order from Python with override manipulators and last-value
  observers: q_k goes into the controller, its step gives tau_k, tau_k goes into the plant, its
  step gives q_{k+1}. The plant starts on the trajectory, q(0) = q_d(0), as in the diagram:
  libcosim shows no output before a first step, so q_d(0) is read from the controller FMU's
  initialisation with fmpy (:func:`trajectory_start`).

Both equal ``blocks run diagrams/scheme_b.yaml`` (q over the whole run). The one-execution
alternative, libcosim's fixed-step (Jacobi) master with the FMUs connected to each other, gives
the plant the torque computed from the previous tick's q: see :func:`libcosim_jacobi`.

Run (the FMUs go to FOLDER, default a temporary folder)::

    python3 examples/two_fmu_cosim.py [FOLDER] [--fmi 2|3] [--steps N]
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CONTROLLER = ROOT / "diagrams" / "scheme_b_controller.yaml"
SCHEME_B = ROOT / "diagrams" / "scheme_b.yaml"
T = 0.005  # s: the diagrams' sample time
NS = 1_000_000_000  # libcosim counts time in ns


def export_fmus(folder, fmi_version: int = 2, delay_outputs: bool = False) -> tuple[Path, Path]:
    """Build (controller FMU, plant FMU) into ``folder``: the controller from
    diagrams/scheme_b_controller.yaml (``delay_outputs``: see blocks.fmu.diagram.diagram_model),
    the plant with scheme_b's parameters (payload 10 kg, Coulomb 5 N·m, viscous 8 N·m·s/rad,
    5 RK4 substeps: the block's defaults)."""
    import blocks
    from blocks.fmu.diagram import export_diagram_fmu
    from blocks.jung_hsia.plant_fmu import export_plant_fmu

    folder = Path(folder)
    tag = f"{'-delayed' if delay_outputs else ''}-fmi{fmi_version}"
    controller = export_diagram_fmu(blocks.load_diagram(CONTROLLER),
                                    folder / f"scheme_b_controller{tag}.fmu",
                                    fmi_version=fmi_version, delay_outputs=delay_outputs)
    plant = export_plant_fmu(folder / f"PumaPlant-fmi{fmi_version}.fmu", fmi_version=fmi_version)
    return controller, plant


def native_q(steps: int) -> np.ndarray:
    """q (rad) of ``blocks run diagrams/scheme_b.yaml`` at ticks 0 … steps − 1, (steps, 3)."""
    import blocks

    run = blocks.Simulator(blocks.load_diagram(SCHEME_B)).run(steps=steps, progress=False)
    return run["plant.q"][:, 0]


# ---------------------------------------------------------------------------- fmpy
class FmpySlave:
    """One co-simulation FMU in fmpy (FMI 2 or 3), its vector variables set and got by name
    (``q``: ``q[1]``… in FMI 2, one array in FMI 3)."""

    def __init__(self, path, instance: str):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave
        from fmpy.fmi3 import FMU3Slave

        md = read_model_description(str(path))
        self.version = int(md.fmiVersion[0])
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        kind = FMU2Slave if self.version == 2 else FMU3Slave
        self.fmu = kind(guid=md.guid, unzipDirectory=extract(str(path)),
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance)
        self.fmu.instantiate()
        if self.version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)

    def _refs(self, name: str, width: int) -> list[int]:
        if self.version == 2:
            return [self.vr[f"{name}[{i}]"] for i in range(1, width + 1)]
        return [self.vr[name]]

    def set(self, name: str, values) -> None:
        values = [float(v) for v in values]
        refs = self._refs(name, len(values))
        (self.fmu.setReal if self.version == 2 else self.fmu.setFloat64)(refs, values)

    def get(self, name: str, width: int = 3) -> np.ndarray:
        refs = self._refs(name, width)
        if self.version == 2:
            return np.array(self.fmu.getReal(refs))
        return np.array(self.fmu.getFloat64(refs, nValues=width))

    def step(self, t: float, h: float) -> None:
        self.fmu.doStep(t, h)

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def fmpy_ordered(controller, plant, steps: int) -> np.ndarray:
    """q (rad) at ticks 0 … steps − 1 of the two FMUs (the controller's outputs read after its
    inputs are set) in fmpy's FMI calls, ordered as the diagram orders its blocks."""
    ctl, arm = FmpySlave(controller, "controller"), FmpySlave(plant, "plant")
    ctl.fmu.exitInitializationMode()
    arm.set("q0", ctl.get("q_d"))      # the plant starts on the trajectory (traj.q_d -> plant.q_init)
    arm.set("qd0", ctl.get("qd_d"))
    arm.fmu.exitInitializationMode()
    q = np.empty((steps, 3))
    for k in range(steps):
        q[k] = arm.get("q")
        for name in ("q", "qd", "qdd"):
            ctl.set(name, q[k] if name == "q" else arm.get(name))
        arm.set("tau", ctl.get("tau"))  # tau_k, from q_k
        ctl.step(k * T, T)
        arm.step(k * T, T)
    ctl.close()
    arm.close()
    return q


# ---------------------------------------------------------------------------- libcosim
class CosimSlave:
    """One FMI 2 FMU as the only slave of its own libcosim execution (fixed step T), with an
    override manipulator for its inputs and a last-value observer for its outputs."""

    def __init__(self, path, instance: str, initial: dict | None = None):
        from fmpy import read_model_description
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimManipulator import CosimManipulator
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy.CosimSlave import CosimLocalSlave

        md = read_model_description(str(path))
        if md.fmiVersion != "2.0":
            raise ValueError(f"{path}: libcosimpy 0.0.6 runs FMI 2.0 FMUs only")
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.execution = CosimExecution.from_step_size(step_size=round(T * NS))
        self.index = self.execution.add_local_slave(
            local_slave=CosimLocalSlave(fmu_path=str(path), instance_name=instance))
        self.override = CosimManipulator.create_override()
        self.observer = CosimObserver.create_last_value()
        self.execution.add_manipulator(manipulator=self.override)
        self.execution.add_observer(observer=self.observer)
        for name, values in (initial or {}).items():
            for i, value in enumerate(values, 1):
                self.execution.real_initial_value(slave_index=self.index,
                                                  variable_reference=self.vr[f"{name}[{i}]"],
                                                  value=float(value))

    def refs(self, name: str, width: int = 3) -> list[int]:
        return [self.vr[f"{name}[{i}]"] for i in range(1, width + 1)]

    def set(self, name: str, values) -> None:
        """The input ``name`` for the next step."""
        self.override.slave_real_values(self.index, self.refs(name, len(values)),
                                        [float(v) for v in values])

    def get(self, name: str, width: int = 3) -> np.ndarray:
        """The output ``name`` after the last step."""
        return np.array(self.observer.last_real_values(self.index, self.refs(name, width)))

    def step(self) -> bool:
        return self.execution.step()


def trajectory_start(controller) -> tuple[np.ndarray, np.ndarray]:
    """(q_d(0) in rad, q̇_d(0) in rad/s): the controller FMU's outputs q_d and qd_d at the end
    of its initialisation, read with fmpy. libcosim shows an FMU's outputs only after a step,
    and the controller's first step needs q(0) = q_d(0) (from q = 0 its error leaves the limit
    |ε| ≤ 2 rad: Discard), so the plant's start comes from here (as the diagram wires
    traj.q_d to plant.q_init)."""
    ctl = FmpySlave(controller, "trajectory")
    ctl.fmu.exitInitializationMode()
    start = ctl.get("q_d"), ctl.get("qd_d")
    ctl.close()
    return start


def libcosim_ordered(delayed_controller, plant, steps: int) -> np.ndarray:
    """q (rad) at ticks 0 … steps − 1 of the two FMI 2 FMUs in libcosim: the controller
    exported with ``delay_outputs`` and the plant, each in its own execution, stepped in order
    (see the module doc)."""
    q0, qd0 = trajectory_start(delayed_controller)
    ctl = CosimSlave(delayed_controller, "controller")
    arm = CosimSlave(plant, "plant", initial={"q0": q0, "qd0": qd0})
    q = np.empty((steps, 3))
    # tick 0's plant outputs are its start (libcosim shows outputs only after a step): q(0),
    # q̇(0) as set, q̈(0) = 0 (PumaPlant's state starts at rest in q̈)
    q[0], qd, qdd = q0, qd0, np.zeros(3)
    for k in range(steps):
        if k:
            q[k], qd, qdd = arm.get("q"), arm.get("qd"), arm.get("qdd")
        ctl.set("q", q[k])
        ctl.set("qd", qd)
        ctl.set("qdd", qdd)
        if not ctl.step():
            raise RuntimeError(f"libcosim: the controller's step at t = {k * T:g} s failed")
        arm.set("tau", ctl.get("tau"))  # tau_k, from q_k: the delayed FMU's last tick
        if not arm.step():
            raise RuntimeError(f"libcosim: the plant's step at t = {k * T:g} s failed")
    return q


def libcosim_jacobi(controller, plant, steps: int) -> tuple[np.ndarray, float | None]:
    """The FMI 2 FMUs in one libcosim execution, connected output to input, its fixed-step
    master (Jacobi: every slave's inputs come from the outputs of the step before): (q at the
    ticks it reached, rad; the time the step that failed started from, s, or None). The
    plant's torque over [t_k, t_k+1] is then the controller's output after its last step,
    computed from q_k-1 (stale; with ``delay_outputs``, tau_k-1): not Scheme B's loop, which
    leaves the controller's limit |ε| ≤ 2 rad (a Discard) within 0.2 s."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    from fmpy import read_model_description

    q0, qd0 = trajectory_start(controller)
    execution = CosimExecution.from_step_size(step_size=round(T * NS))
    vr = {}
    index = {}
    for name, path in (("controller", controller), ("plant", plant)):
        vr[name] = {v.name: v.valueReference for v in read_model_description(str(path)).modelVariables}
        index[name] = execution.add_local_slave(local_slave=CosimLocalSlave(fmu_path=str(path),
                                                                           instance_name=name))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    for i in range(1, 4):
        for var, values in (("q0", q0), ("qd0", qd0)):
            execution.real_initial_value(slave_index=index["plant"],
                                         variable_reference=vr["plant"][f"{var}[{i}]"],
                                         value=float(values[i - 1]))
        for src, dst, out, inp in (("plant", "controller", "q", "q"), ("plant", "controller", "qd", "qd"),
                                   ("plant", "controller", "qdd", "qdd"),
                                   ("controller", "plant", "tau", "tau")):
            execution.connect_real_variables(index[src], vr[src][f"{out}[{i}]"],
                                             index[dst], vr[dst][f"{inp}[{i}]"])
    q_refs = [vr["plant"][f"q[{i}]"] for i in range(1, 4)]
    q = [np.array(q0)]
    for k in range(1, steps):
        if not execution.step():  # the step from t_k-1 failed
            return np.array(q), (k - 1) * T
        q.append(np.array(observer.last_real_values(index["plant"], q_refs)))
    return np.array(q), None


def main(argv=None) -> dict:
    """Export, co-simulate, print the max |Δq| of each master against the native run; returns
    {master: max |Δq| in rad}."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folder", nargs="?", help="where the FMUs go (default: a temporary folder)")
    parser.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version (default 2)")
    parser.add_argument("--steps", type=int, default=1600, help="ticks of T = 5 ms (default: "
                                                                "scheme_b's 8 s)")
    args = parser.parse_args(argv)
    if args.fmi == 2:
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

        log_output_level(CosimLogLevel.ERROR)  # libcosim's default: every FMI call on stderr
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(args.folder or scratch)
        folder.mkdir(parents=True, exist_ok=True)
        native = native_q(args.steps)
        controller, plant = export_fmus(folder, args.fmi)
        diffs = {"fmpy": float(np.abs(fmpy_ordered(controller, plant, args.steps) - native).max())}
        print(f"fmpy, ordered master (FMI {args.fmi}): max |dq| = {diffs['fmpy']:.3g} rad "
              f"over {args.steps} steps of {T} s")
        if args.fmi == 2:
            delayed, _ = export_fmus(folder, 2, delay_outputs=True)
            cosim = libcosim_ordered(delayed, plant, args.steps)
            diffs["libcosim"] = float(np.abs(cosim - native).max())
            print(f"libcosim, two executions stepped in order (FMI 2): max |dq| = "
                  f"{diffs['libcosim']:.3g} rad over {args.steps} steps")
        else:
            print("libcosim: skipped (libcosimpy 0.0.6 loads FMI 2.0 FMUs only; run with --fmi 2)")
    return diffs


if __name__ == "__main__":
    main()
