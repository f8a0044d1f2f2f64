"""One FMU instance per batch row of the FMU block: fmpy's co-simulation slave (or, for
:mod:`blocks.fmu.exchange`, its model), the messages it logs, and its FMI calls (set, get,
doStep) with their failures turned into errors that name the block, the FMU and its log."""
from __future__ import annotations

import collections
import os
import shutil
from typing import TYPE_CHECKING

import numpy as np

from ..core.errors import BlocksError, DiagramError, DivergenceError
from .ports import Group
from .start_values import StartValue

if TYPE_CHECKING:
    from .block import FMU

DISCARD, ERROR = 2, 3
FMI2_LAST_SUCCESSFUL_TIME, FMI2_TERMINATED = 2, 3  # fmi2StatusKind


class FMUError(BlocksError):
    """An FMU returned Error or Fatal while the diagram ran (the message has its log)."""


def _release(fmus, folder):
    for fmu in fmus:
        fmu.free()
    shutil.rmtree(folder, ignore_errors=True)


class _Instance:
    """One FMU instance (one batch row) and the last messages it logged."""

    def __init__(self, block: FMU, folder: str, name: str):
        from fmpy.fmi2 import FMU2Model, FMU2Slave
        from fmpy.fmi3 import FMU3Model, FMU3Slave

        self.block, self.name = block, name
        self.log = collections.deque(maxlen=8)
        md = block.md
        exchanging = getattr(block, "exchanging", False)
        cls = {(2, False): FMU2Slave, (3, False): FMU3Slave, (2, True): FMU2Model,
               (3, True): FMU3Model}[(block.fmi_version, exchanging)]
        interface = md.modelExchange if exchanging else md.coSimulation
        self.v3 = block.fmi_version == 3
        self.initialised = False
        self.discarded = False  # this row's FMU discarded a step or ended: not stepped again
        self.ended = None  # (message, time) once the FMU has ended the simulation
        self.live = False
        try:
            # loads the binary: a corrupt one fails here, and fmpy then leaves the working
            # folder in the FMU's binaries/ (it changes there to load), which is removed
            cwd = os.getcwd()
            try:
                self.slave = cls(guid=md.guid, unzipDirectory=folder,
                                 modelIdentifier=interface.modelIdentifier, instanceName=name)
            finally:
                os.chdir(cwd)
            if self.v3:
                self.slave.instantiate(loggingOn=True, logMessage=self._on_log3)
            else:
                from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, calloc, free)

                cb = fmi2CallbackFunctions()
                cb.logger = fmi2CallbackLoggerTYPE(self._on_log2)
                cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
                cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
                self._callbacks = cb  # kept alive as long as the instance
                self.slave.instantiate(callbacks=cb, loggingOn=True)
        except Exception as exc:
            raise DiagramError(f"cannot instantiate {block.fmu_path.name}: {exc}{self._last_log()}",
                               block=block.name, location=block.location) from None
        self.live = True
        # Real and Integer outputs are read with one get call per type, into their columns
        self.stepping = False  # initialisation has ended: doStep may be called
        self.out_reads = []
        for kind in ("float", "int"):
            refs, columns, offset = [], [], 0
            for g in block.held_outputs:
                if g.type == kind:
                    refs += g.refs
                    columns += range(offset, offset + g.width)
                offset += g.width
            if refs:
                self.out_reads.append((kind, refs, np.array(columns)))

    def _on_log2(self, env, instance, status, category, message):
        self.log.append((status, (message or b"").decode(errors="replace").replace("%%", "%")))

    def _on_log3(self, env, status, category, message):
        self.log.append((status, (message or b"").decode(errors="replace")))

    def _last_log(self) -> str:
        return f" (FMU log: {self.log[-1][1]})" if self.log else ""

    def _fail(self, what: str, exc: Exception) -> DiagramError:
        log = "" if isinstance(exc, FMUError) else self._last_log()  # an FMUError has it already
        return DiagramError(f"{self.block.fmu_path.name}: {what} failed: {exc}{log}",
                            block=self.block.name, location=self.block.location)

    def start(self, fixed, starts=()):
        """From any state back to initialisation mode with the diagram's start and parameter
        values (start values in the state fmpy sets them in: before or after entering it)."""
        s = self.slave
        self.discarded = False
        self.ended = None
        self.stepping = False
        try:
            if self.initialised:
                s.reset()
            if not self.v3:
                s.setupExperiment(startTime=0.0)
            for value in starts:
                if value.instantiated:
                    self.set_start(value)
            if self.v3:
                s.enterInitializationMode(startTime=0.0)
            else:
                s.enterInitializationMode()
            for value in starts:
                if not value.instantiated:
                    self.set_start(value)
            for group, values in fixed:
                self.set(group, values)
        except DiagramError:
            raise
        except Exception as exc:
            raise self._fail("initialisation", exc) from None
        self.initialised = True

    def set(self, group: Group, values):
        s = self.slave
        try:
            if group.type == "int":
                ints = [int(round(float(v))) for v in np.ravel(values)]
                (s.setInt32 if self.v3 else s.setInteger)(group.refs, ints)
            else:
                (s.setFloat64 if self.v3 else s.setReal)(group.refs, [float(v) for v in np.ravel(values)])
        except Exception as exc:
            raise FMUError(f"{self.block.fmu_path.name} rejected {group.name} = "
                           f"{np.ravel(values).tolist()}: {exc}{self._last_log()}") from None

    def set_start(self, value: StartValue):
        try:
            getattr(self.slave, "set" + value.setter)([value.ref], list(value.values))
        except Exception as exc:
            raise FMUError(f"{self.block.fmu_path.name} rejected the start value {value.name} = "
                           f"{list(value.values)}: {exc}{self._last_log()}") from None

    def exit_initialisation(self):
        try:
            self.slave.exitInitializationMode()
        except Exception as exc:
            raise self._fail("exitInitializationMode", exc) from None
        self.stepping = True

    def _get(self, kind: str, refs: list[int], n: int) -> list:
        """n values of the variables ``refs`` (FMI 3: arrays of n elements in all) of ``kind``."""
        s = self.slave
        if kind == "int":
            return s.getInt32(refs, nValues=n) if self.v3 else s.getInteger(refs)
        return s.getFloat64(refs, nValues=n) if self.v3 else s.getReal(refs)

    def read(self, group: Group) -> list:
        """The values of one output group now (FMI get)."""
        try:
            return self._get(group.type, group.refs, group.width)
        except Exception as exc:
            raise FMUError(f"{self.block.fmu_path.name}: reading {group.name} failed: {exc}"
                           f"{self._last_log()}") from None

    def read_outputs(self, out: np.ndarray):
        for kind, refs, columns in self.out_reads:
            out[columns] = self._get(kind, refs, len(columns))

    def step(self, t: float, dt: float, row: int) -> float:
        """doStep from t over dt s; returns the time reached. An FMU that ends the simulation
        (FMI 3 terminateSimulation, FMI 2 Discard with fmi2Terminated) sets ``ended``."""
        from fmpy.fmi1 import FMICallException

        what = f"block '{self.block.name}': {self.block.fmu_path.name} (batch row {row})"
        try:
            if self.v3:
                _, terminate, _, reached = self.slave.doStep(currentCommunicationPoint=t,
                                                             communicationStepSize=dt)
                if terminate:
                    self._end(what, reached)
                return reached if terminate else t + dt
            self.slave.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
            return t + dt
        except FMICallException as exc:
            log = self.log[-1][1] if self.log else "no message"
            if exc.status == DISCARD and not self.v3 and self._fmi2_terminated():
                reached = self.slave.getRealStatus(FMI2_LAST_SUCCESSFUL_TIME)
                self._end(what, reached)
                return reached
            if exc.status == DISCARD:
                raise DivergenceError(
                    f"diverged at t = {t:.6g} s: {what} discarded the step to {t + dt:.6g} s: {log}",
                    block=self.block.name, signal=f"{self.block.name}.{self.block.state_name}",
                    time=t, batch_index=row, value=float("nan")) from None
            raise FMUError(f"{what} returned {'Fatal' if exc.status > ERROR else 'Error'} "
                           f"from doStep: {log}") from None

    def _fmi2_terminated(self) -> bool:
        try:
            return bool(self.slave.getBooleanStatus(FMI2_TERMINATED))
        except Exception:  # noqa: BLE001 - an FMU without the status has not terminated
            return False

    def _end(self, what: str, reached: float) -> None:
        log = self.log[-1][1] if self.log else "no message"
        self.ended = (f"{what} ended the simulation: {log}", float(reached))

    def free(self):
        if self.live:
            self.live = False
            try:
                self.slave.freeInstance()
            except Exception:  # noqa: BLE001 - releasing at exit must never raise
                pass
