"""The structs Python fills with ctypes are checked against the C's own sizeof and offsetof
when a library loads, and the tick runner takes a compiled kernel only in the form it was given
(no reverse-engineering of functools.partial through CPython internals)."""
from __future__ import annotations

import ctypes
import functools
import shutil
from pathlib import Path

import numpy as np
import pytest

from blocks.codegen import build, native_kernels, runner
from blocks.codegen.build import BuildError, compiler, host_library
from blocks.codegen.layout import check_layout
from blocks.core import Simulator
from blocks.io import load_diagram

ROOT = Path(__file__).resolve().parents[2]
DIAGRAMS = ROOT / "diagrams"
LOOP = ROOT / "tests" / "diagrams" / "first_order_loop.yaml"  # runs in the tick runner

pytestmark = pytest.mark.skipif(shutil.which(compiler()[0]) is None, reason="no C compiler")

JOB_C = {"job.c": "typedef struct { long rows; double *p; long step; } Job;\n"
                  "long job_rows(const Job *job) { return job->rows; }\n"}


class Job(ctypes.Structure):
    _fields_ = [("rows", ctypes.c_long), ("p", ctypes.c_void_p), ("step", ctypes.c_long)]


class JobOutOfOrder(ctypes.Structure):
    _fields_ = [("rows", ctypes.c_long), ("step", ctypes.c_long), ("p", ctypes.c_void_p)]


class JobNarrowRows(ctypes.Structure):  # the same offsets and size: only a field's size differs
    _fields_ = [("rows", ctypes.c_int), ("p", ctypes.c_void_p), ("step", ctypes.c_long)]


class JobWithExtra(ctypes.Structure):
    _fields_ = Job._fields_ + [("extra", ctypes.c_long)]


class JobTooShort(ctypes.Structure):
    _fields_ = Job._fields_[:2]


@pytest.fixture
def own_cache(monkeypatch, tmp_path):
    monkeypatch.setenv("BLOCKS_CACHE", str(tmp_path))


def _job_library(mirror):  # in the tests' own cache (own_cache)
    return host_library("job", JOB_C, ["job.c"], mirrors=(("job.c", (("Job", mirror),)),))


def test_a_mirror_in_step_with_its_c_loads(own_cache):
    lib = _job_library(Job)
    lib.job_rows.argtypes, lib.job_rows.restype = [ctypes.POINTER(Job)], ctypes.c_long
    assert lib.job_rows(Job(rows=7)) == 7


@pytest.mark.parametrize("mirror, says", [
    (JobOutOfOrder, "the offset of field 'step' of struct Job is 16 bytes in the C and 8 in its "
                    "ctypes mirror test_layout.JobOutOfOrder"),
    (JobNarrowRows, "the size of field 'rows' of struct Job is 8 bytes in the C and 4"),
    (JobTooShort, "the size of struct Job is 24 bytes in the C and 16"),
])
def test_a_mirror_out_of_step_is_refused_naming_struct_and_field(own_cache, mirror, says):
    with pytest.raises(BuildError) as err:
        _job_library(mirror)
    assert f"the compiled library job: job.c: {says}" in str(err.value)


def test_a_field_the_c_lacks_is_a_compile_error_naming_it(own_cache):
    with pytest.raises(BuildError, match="has no member named .extra."):  # gcc's quotes
        _job_library(JobWithExtra)


@pytest.mark.study  # the study's compiled library, with the toolkit's
def test_every_mirror_of_the_engines_libraries_matches_its_c():
    from blocks.jung_hsia.compiled import engine

    engine.compiled_library(), runner.runner_library(), native_kernels.kernel_library()
    # the loaders checked it; here again, that the check covers every struct Python fills
    mirrored = {cls for _, structs in engine._mirrors() for _, cls in structs}
    assert {engine.PumaModel, engine._PlantRows, engine._TorqueRows, engine._WristRows,
            engine._Rows, engine._NNRows} <= mirrored
    assert {cls for _, cls in native_kernels._STRUCTS} >= {
        v for v in vars(native_kernels).values()
        if isinstance(v, type) and issubclass(v, ctypes.Structure)}
    check_layout(engine.compiled_library(), engine._mirrors())


def test_the_runners_struct_out_of_step_falls_back_with_a_notice(monkeypatch, capsys):
    """Runner.done as a C int in Python: the offsets and the struct's size stay the same, the C
    would write 8 bytes into 4. The runner is not used; the run keeps the Python loop."""
    class NarrowDone(ctypes.Structure):
        _fields_ = [(name, ctypes.c_int if name == "done" else kind) for name, kind in runner._Runner._fields_]

    assert ctypes.sizeof(NarrowDone) == ctypes.sizeof(runner._Runner)
    monkeypatch.setattr(runner, "_Runner", NarrowDone)
    monkeypatch.setattr(build, "_noticed", set())
    with pytest.raises(BuildError, match="field 'done' of struct Runner is 8 bytes in the C and 4"):
        runner.runner_library()
    assert Simulator(load_diagram(LOOP), engine="compiled").meta["tick_loop"] != "native"
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "compiled tick runner unavailable" in err and "Runner" in err


@pytest.mark.study  # the study's compiled kernels
def test_a_compiled_kernel_carries_its_native_form():
    from blocks.jung_hsia.compiled import engine
    from blocks.jung_hsia.robot import wrist_position

    lib = engine.compiled_library()

    class Context:
        pass

    ctx = Context()
    ctx.name, ctx.batch, ctx.q, ctx.x = "wrist", 2, np.array([[0.1, 0.2, 0.3], [0.0, -0.5, 1.0]]), np.zeros((2, 3))
    (call,) = engine.wrist_kernel(ctx)
    native = call.native_kernel
    assert native.address == ctypes.cast(lib.puma_wrist_rows, ctypes.c_void_p).value
    assert native.job == ctypes.addressof(native.keep) and native.kind == runner.JOB
    call()  # and the Python loop's call runs the same C on the same job
    np.testing.assert_allclose(ctx.x, wrist_position(ctx.q), rtol=0, atol=1e-15)


@pytest.mark.study  # the study's compiled kernels
def test_the_runner_does_not_guess_a_native_form_from_a_partial(monkeypatch):
    """A plain functools.partial(cfunc, ctypes.byref(job)) was taken apart through
    CArgObject._obj; now only a kernel that says what it is (runner.job_call) runs in the
    runner, and a plan with any other callable keeps the Python loop."""
    from blocks.jung_hsia.arm import WristPosition
    from blocks.jung_hsia.compiled import engine

    lib = engine.compiled_library()

    def plain_partial(block, ctx):
        (call,) = engine.wrist_kernel(ctx)
        assert call.func is lib.puma_wrist_rows
        return [functools.partial(call.func, *call.args)], None

    diagram = load_diagram(DIAGRAMS / "scheme_b.yaml")
    assert any(isinstance(b, WristPosition) for b in diagram.blocks.values())
    reference = Simulator(diagram, engine="compiled")
    assert reference.meta["tick_loop"] == "native"
    from blocks.core import engines
    monkeypatch.setitem(engines._IMPLEMENTATIONS, (WristPosition, "compiled"),
                        engines._Implementation(plain_partial))
    sim = Simulator(load_diagram(DIAGRAMS / "scheme_b.yaml"), engine="compiled")
    assert sim.meta["tick_loop"] != "native"
    a, b = reference.run(steps=50, progress=False), sim.run(steps=50, progress=False)
    for name in a.names:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def test_job_call_refuses_a_function_it_cannot_run_natively(own_cache):
    lib = _job_library(Job)
    lib.job_rows.argtypes, lib.job_rows.restype = [ctypes.POINTER(Job)], ctypes.c_long  # returns a long
    with pytest.raises(TypeError, match="job_rows: a kernel takes a job pointer"):
        runner.job_call(lib.job_rows, Job())
