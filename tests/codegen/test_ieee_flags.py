"""Fast-math flags in $CC cannot turn IEEE arithmetic off: the divergence checks stay, the bits
stay, and a library that is not IEEE all the same (a wrapper that appends its own flags) is
refused when built, before this process loads it.

Libraries built with such flags are loaded in child processes only: gcc links crtfastmath.o
into them, which sets flush-to-zero for the whole process that loads one (so the test process's
numpy would change)."""
from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from blocks.codegen import build
from blocks.codegen.build import BuildError, build_library, compiler
from blocks.core import DivergenceError, Simulator
from blocks.io import load_diagram

ROOT = Path(__file__).resolve().parents[2]
DIAGRAMS = ROOT / "diagrams"

pytestmark = pytest.mark.skipif(shutil.which(compiler()[0]) is None or "gcc" not in
                                subprocess.run([*compiler(), "--version"], capture_output=True,
                                               text=True).stdout.lower(),
                                reason="the flags are gcc's; no gcc here")

# (-Ofast and -ffp-contract=fast were undone before IEEE_FLAGS too, by CFLAGS' own -O2 and
# -ffp-contract=off: kept so that an order of flags that lets them through fails)
FAST_MATH = ["-ffast-math", "-Ofast", "-ffinite-math-only", "-funsafe-math-optimizations",
             "-fassociative-math -fno-signed-zeros -fno-trapping-math", "-freciprocal-math",
             "-ffp-contract=fast"]

# the divergence check of the tick runner and the simulator (x * 0 is NaN unless x is finite),
# and witnesses that give another answer where the compiler reassociates, fuses, divides by a
# reciprocal or drops the sign of zero; the values come in at run time, so nothing is folded
_ARITHMETIC_C = r"""
#include <math.h>
int tripped(const double *a, long n)
{
    double s = 0.0;
    long i;
    for (i = 0; i < n; ++i) s += a[i] * 0.0;
    return s != 0.0;
}
int finite_value(double x) { return isfinite(x); }
double reassociated(double big, double one) { return (big + one) - big; }
double fused(double a, double c) { return a * a - c; }
void divided(const double *x, double y, double *out) { int i; for (i = 0; i < 3; ++i) out[i] = x[i] / y; }
double plus_zero(double x) { return x + 0.0; }
"""

_CHILD = r"""
import ctypes, json, sys
import numpy as np
from blocks.codegen.build import build_library, load_library
lib = load_library(build_library("ieee", {"a.c": sys.argv[1]}, ["a.c"]))
d = ctypes.c_double
for name, args, res in (("tripped", [ctypes.c_void_p, ctypes.c_long], ctypes.c_int),
                        ("finite_value", [d], ctypes.c_int), ("reassociated", [d, d], d),
                        ("fused", [d, d], d), ("divided", [ctypes.c_void_p, d, ctypes.c_void_p], None),
                        ("plus_zero", [d], d)):
    getattr(lib, name).argtypes, getattr(lib, name).restype = args, res
with_inf = np.array([1.0, float("inf"), 2.0])
with_nan = np.array([1.0, 2.0, float("nan")])
numerators, quotients = np.array([5.0, 6.0, 7.0]), np.zeros(3)
lib.divided(numerators.ctypes.data, 3.0, quotients.ctypes.data)
print(json.dumps({
    "trips on inf": lib.tripped(with_inf.ctypes.data, 3), "trips on nan": lib.tripped(with_nan.ctypes.data, 3),
    "inf finite": lib.finite_value(float("inf")), "reassociated": lib.reassociated(2.0 ** 53, 1.0),
    "fused": lib.fused(1 + 2.0 ** -30, 1 + 2.0 ** -29), "divided": quotients.tolist(),
    "plus zero": repr(lib.plus_zero(-0.0)),
    "subnormal after load": float(np.float64(2.0 ** -1022) * 0.5)}))
"""


def _child_env(tmp_path, cc: str) -> dict:
    return {**os.environ, "CC": cc, "BLOCKS_CACHE": str(tmp_path / "cache"),
            # this checkout's blocks first; the rest kept (without the study: what keeps it out)
            "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")])}


@pytest.mark.parametrize("flags", FAST_MATH)
def test_fast_math_in_cc_leaves_the_arithmetic_ieee(tmp_path, flags):
    cc = " ".join(compiler()) + " " + flags
    proc = subprocess.run([sys.executable, "-c", _CHILD, _ARITHMETIC_C], env=_child_env(tmp_path, cc),
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout) == {
        "trips on inf": 1, "trips on nan": 1, "inf finite": 0, "reassociated": 0.0, "fused": 0.0,
        "divided": [5.0 / 3.0, 6.0 / 3.0, 7.0 / 3.0], "plus zero": "0.0", "subnormal after load": 2.0 ** -1023}


_DIVERGING = {"nan": ("scheme_b", ["nn.eta=50.0"]), "limit": ("scheme_c", [])}

_RUN_CHILD = r"""
import json, sys
import numpy as np
from blocks.core import DivergenceError, Simulator
from blocks.io import load_diagram
diagram, overrides, out = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3]
sim = Simulator(load_diagram(diagram, overrides), engine="compiled")
assert sim.meta["tick_loop"] == "native"  # the tick runner's own check is under test too
try:
    res, error = sim.run(steps=1600, progress=False), None
except DivergenceError as exc:
    res, error = exc.results, str(exc)
np.savez(out, **{name: res[name] for name in res.names})
print(json.dumps({"error": error, "tick": sim.k, "compiled": sim.plan.engines.get("plant") == "compiled"}))
"""


def _run_here(diagram, overrides, engine):
    sim = Simulator(load_diagram(diagram, overrides), engine=engine)
    try:
        res, error = sim.run(steps=1600, progress=False), None
    except DivergenceError as exc:
        res, error = exc.results, str(exc)
    return {"error": error, "tick": sim.k}, res


@pytest.fixture(scope="module")
def fast_math_cache(tmp_path_factory):
    """One cache for the engine built by CC="gcc -ffast-math" (some 10 s), shared by the cases."""
    return tmp_path_factory.mktemp("fast-math")


@pytest.mark.parametrize("case", [pytest.param(case, marks=pytest.mark.study) for case in _DIVERGING])  # paper diagrams
def test_a_fast_math_cc_stops_a_diverging_run_as_numpy_does_with_the_same_bits(tmp_path, fast_math_cache,
                                                                                case):
    """CC="gcc -ffast-math": the plant's NaN (tick 4) and the limit of Scheme C (tick 1015, by
    the tick runner) stop the compiled run where numpy stops it, and every recorded value has
    the bits of the default build (before: the NaN run went on to tick 1600)."""
    name, overrides = _DIVERGING[case]
    diagram = DIAGRAMS / f"{name}.yaml"
    cc = " ".join(compiler()) + " -ffast-math"
    out = tmp_path / "fast.npz"
    proc = subprocess.run([sys.executable, "-c", _RUN_CHILD, str(diagram), json.dumps(overrides), str(out)],
                          env=_child_env(fast_math_cache, cc), capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    fast = json.loads(proc.stdout)
    assert fast.pop("compiled") and "unavailable" not in proc.stderr  # it did not fall back
    default, default_res = _run_here(diagram, overrides, "compiled")
    numpy_outcome, _ = _run_here(diagram, overrides, "numpy")
    assert fast == default and fast["error"] is not None
    if case == "nan":  # the limit case is chaotic: numpy's round-off may cross it elsewhere
        assert fast == numpy_outcome
    recorded = np.load(out)
    assert sorted(recorded.files) == sorted(default_res.names)
    for column in default_res.names:
        np.testing.assert_array_equal(recorded[column], default_res[column], err_msg=column)


def _wrapper_compiler(tmp_path, appended: str) -> Path:
    """A compiler that puts ``appended`` after every flag blocks gives it (as a wrapper may)."""
    script = tmp_path / "cc"
    script.write_text(f'#!/bin/sh\nexec "$REAL" "$@" {appended}\n')
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    return script


_REFUSED_CHILD = r"""
import json, sys
import numpy as np
from blocks.codegen.build import BuildError
from blocks.codegen.runner import runner_library
from blocks.core import Simulator
from blocks.io import load_diagram

def subnormal():  # the bits: under DAZ even repr() of a subnormal float says 0.0
    return int((np.array([2.0 ** -1022]) * 0.5).view(np.int64)[0])

outcome = {"before": subnormal()}
try:
    runner_library()
    outcome["refused"] = None
except BuildError as exc:
    outcome["refused"] = str(exc)
outcome["after refusal"] = subnormal()
res = Simulator(load_diagram(sys.argv[1]), engine="compiled").run(steps=5, progress=False)
outcome["engine"], outcome["after run"] = res.meta["engine"], subnormal()
print(json.dumps(outcome))
"""


def test_a_refused_fast_math_library_leaves_the_process_ieee(tmp_path):
    """A wrapper that appends -ffast-math links crtfastmath.o, whose constructor sets
    flush-to-zero on the thread that loads the library. The library is found out before this
    process loads it, so the numpy fallback stays IEEE (before: the refusal came after
    dlopen, and 2^-1022 * 0.5 was 0.0 from then on), and nothing unverified is left in the
    cache under a name a later process would load."""
    env = {**_child_env(tmp_path, str(_wrapper_compiler(tmp_path, "-ffast-math"))),
           "REAL": shutil.which(compiler()[0])}
    proc = subprocess.run([sys.executable, "-c", _REFUSED_CHILD, str(DIAGRAMS / "example_lqr.yaml")],
                          env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    outcome = json.loads(proc.stdout)
    assert "does not do IEEE arithmetic" in outcome.pop("refused")
    half = int(np.array([2.0 ** -1023]).view(np.int64)[0])  # 2^-1023: 0x0008000000000000
    assert outcome == {"before": half, "after refusal": half, "engine": "numpy", "after run": half}
    (notice,) = proc.stderr.splitlines()
    assert notice.startswith("blocks: compiled engine unavailable, using numpy (")
    assert "subnormal numbers are flushed to zero" in notice
    assert not list((tmp_path / "cache").glob("*.so")) and not list((tmp_path / "cache").glob("*.sha256"))


@pytest.mark.parametrize("appended, says", [("-ffinite-math-only", "taken for finite numbers"),
                                            ("-fassociative-math -fno-signed-zeros -fno-trapping-math",
                                             "reassociated"),
                                            ("-ffp-contract=fast -mfma", "fused")])
def test_a_library_built_without_ieee_all_the_same_is_refused_when_built(monkeypatch, tmp_path,
                                                                          appended, says):
    """Flags after blocks' own win over them: the probe compiled into every library finds out
    in a child process, and the library is neither cached nor loaded here."""
    if appended.endswith("-mfma") and os.uname().machine != "x86_64":
        pytest.skip("an x86-64 flag")
    monkeypatch.setenv("REAL", shutil.which(compiler()[0]))
    monkeypatch.setenv("CC", str(_wrapper_compiler(tmp_path, appended)))
    monkeypatch.setenv("BLOCKS_CACHE", str(tmp_path / "cache"))
    with pytest.raises(BuildError, match=f"twice does not do IEEE arithmetic .*{says}"):
        build_library("twice", {"x.c": "double twice(double v) { return 2.0 * v; }\n"}, ["x.c"])
    assert not list((tmp_path / "cache").iterdir())
    assert np.float64(2.0 ** -1022) * 0.5 == 2.0 ** -1023


def test_the_flags_come_after_the_users(monkeypatch, tmp_path):
    """The order the fix depends on: $CC's words, then CFLAGS with the IEEE flags in it."""
    log = tmp_path / "log"
    script = tmp_path / "cc"
    script.write_text(f'#!/bin/sh\necho "$*" >> "{log}"\nexec "$REAL" "$@"\n')
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    monkeypatch.setenv("REAL", shutil.which(compiler()[0]))
    monkeypatch.setenv("CC", f"{script} -ffast-math")
    monkeypatch.setenv("BLOCKS_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(build, "_tuning_failed", set())
    build_library("twice", {"x.c": "double twice(double v) { return 2.0 * v; }\n"}, ["x.c"])
    (command,) = [line.split() for line in log.read_text().splitlines() if "x.c" in line]
    assert command.index("-ffast-math") < command.index("-fno-fast-math") < command.index(
        "-fno-unsafe-math-optimizations") < command.index("-ffp-contract=off")
