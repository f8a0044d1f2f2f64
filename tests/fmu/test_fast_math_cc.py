"""An FMU built by a $CC with fast-math flags still does IEEE arithmetic: its own overflow check
discards the step that overflows, as the default build's does (the build puts blocks' IEEE
flags after the user's). In a child process: a library gcc links crtfastmath.o into sets
flush-to-zero for the whole process that loads it."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from blocks.codegen.build import compiler

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.study  # the study's plant FMU: its C checks a substep for overflow

_CHILD = r"""
import json, sys
import numpy as np
from blocks.core.errors import DivergenceError
from blocks.core.simulator import Simulator
from blocks.jung_hsia.plant_fmu import export_plant_fmu
from blocks.io import diagram_from_text
path = export_plant_fmu(sys.argv[1], fmi_version=int(sys.argv[2]))
diagram = '''
T: 0.005
blocks:
  tau:   {type: Step, params: {time: 0.02, before: [0.0, 0.0, 0.0], after: [1.0e30, 1.0e30, 1.0e30]}}
  plant: {type: FMU, params: {path: '%s'}}
wires:
  - tau.y -> plant.tau
record: [plant.q]
''' % path
try:
    Simulator(diagram_from_text(diagram)).run(0.1)
    outcome = {"error": None}
except DivergenceError as exc:
    outcome = {"error": str(exc), "block": exc.block, "time": exc.time, "kept": len(exc.results)}
outcome["subnormal after"] = float(np.float64(2.0 ** -1022) * 0.5)
print(json.dumps(outcome))
"""


@pytest.mark.skipif(shutil.which(compiler()[0]) is None, reason="no C compiler")
@pytest.mark.parametrize("fmi_version", [2, 3])
def test_an_fmu_built_with_fast_math_still_discards_an_overflowing_step(tmp_path, fmi_version):
    env = {**os.environ, "CC": " ".join(compiler()) + " -ffast-math",
           "PYTHONPATH": str(ROOT / "src")}
    proc = subprocess.run([sys.executable, "-c", _CHILD, str(tmp_path / "plant.fmu"), str(fmi_version)],
                          env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    outcome = json.loads(proc.stdout)
    assert outcome["error"] is not None and "overflowed in RK4 substep" in outcome["error"]
    assert (outcome["block"], outcome["time"], outcome["kept"]) == ("plant", 0.02, 5)
    assert outcome["subnormal after"] == 2.0 ** -1023
