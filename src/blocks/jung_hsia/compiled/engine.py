"""The study's C bound with ctypes: the robot blocks' and the NN's batched kernels.

:mod:`blocks.jung_hsia.compiled.implementations` registers them as the blocks' ``compiled``
implementations (:mod:`blocks.core.engines`); the C (:mod:`.puma`, :mod:`.batch`, :mod:`.nn`)
is compiled with ``$CC`` at first use into the cache (:mod:`blocks.codegen.build`). Where it
cannot be built or loaded the blocks run their numpy code, with a one-line notice.

Why ctypes on generated C rather than numba (measured on this shared 2-core machine, load ~5):
the C is the FMU's code (one source of truth) and needs only the standard library and a C
compiler; a cached build loads in milliseconds and a one-argument foreign call costs about a
microsecond, so one plant sample (21 dynamics evaluations) costs 13-18 µs.  numba 0.68 with
llvmlite installs 208 MB, imports in 0.7 s, spent 24 s compiling a direct port of the plant
step at its first call, which then ran at 212 µs per sample, and would still have to be
checked against the C the FMU uses.  cffi would add nothing ctypes lacks here.
"""
from __future__ import annotations

import ctypes
import functools

import numpy as np

from ..robot.dynamics import _coefficients
from . import batch
from blocks.codegen.build import BuildError, host_library  # noqa: F401  (raised by compiled_library)
from .nn import MAX_HIDDEN as NN_MAX_HIDDEN, MAX_INPUTS as NN_MAX_INPUTS
from .puma import NCOLS, NPAIRS, coefficient_pattern, duplicate_columns, merged_layout
from blocks.codegen.runner import job_call

__all__ = ["compiled_library", "PumaModel", "model_table", "plant_kernels", "torque_kernel",
           "wrist_kernel", "NNJob", "nn_job"]

_c_long, _c_double = ctypes.c_long, ctypes.c_double
_p_double = ctypes.POINTER(ctypes.c_double)


class PumaModel(ctypes.Structure):
    """The C ``PumaModel``: row-major (64, 39) coefficients and the friction (N·m, N·m·s/rad)."""

    _fields_ = [("coef", _c_double * (NPAIRS * NCOLS)), ("coulomb", _c_double * 3),
                ("viscous", _c_double * 3)]


_p_long = ctypes.POINTER(_c_long)


class _PlantRows(ctypes.Structure):
    _fields_ = [("merged", _p_double), ("model_of_row", _p_long), ("lanes", _p_double),
                ("rows", _c_long), ("x", _p_double), ("x_step", _c_long), ("tau", _p_double),
                ("tau_step", _c_long), ("q", _p_double), ("q_step", _c_long), ("qd", _p_double),
                ("qd_step", _c_long), ("qdd", _p_double), ("qdd_step", _c_long), ("dt", _c_double),
                ("substeps", _c_long)]


class _TorqueRows(ctypes.Structure):
    _fields_ = [("merged", _p_double), ("model_of_row", _p_long), ("lanes", _p_double),
                ("kp", _p_double), ("kd", _p_double), ("gain_step", _c_long), ("rows", _c_long)]
    _fields_ += [(name, _p_double if i % 2 == 0 else _c_long)
                 for name in ("q_r", "qd_r", "qdd_r", "q", "qd", "tau")
                 for i, name in enumerate((name, name + "_step"))]


class _WristRows(ctypes.Structure):
    _fields_ = [(name, _c_double) for name in ("a1", "a2", "a3", "d1", "z_offset", "d4")] + [
        ("rows", _c_long), ("q", _p_double), ("q_step", _c_long), ("x", _p_double), ("x_step", _c_long)]


class _Rows(ctypes.Structure):
    _fields_ = [("p", _p_double), ("step", _c_long)]


_NN_ROWS = ("kp", "kd", "eta", "alpha", "scale")  # one value for all rows, or one per row
_NN_PORTS = ("q_d", "qd_d", "qdd_d", "eps", "eps_dot", "eps_ddot", "phi_p", "phi_d", "phi_a")
_NN_STATES = ("W1", "W2", "dW1", "dW2", "x_prev", "h_prev", "primed")
_NN_SCRATCH = ("x", "h", "grad")


class _NNRows(ctypes.Structure):
    _fields_ = ([(name, _c_long) for name in ("rows", "n", "n_hidden", "n_out", "sigmoid", "literal")]
                + [(name, _Rows) for name in _NN_ROWS + _NN_PORTS + _NN_STATES + _NN_SCRATCH]
                # the torque compensator's D̂(q_prev): puma_terms_merged, its merged model, q, q_prev
                + [("terms", ctypes.c_void_p), ("merged", _p_double), ("q", _Rows), ("q_prev", _Rows)])


@functools.lru_cache(maxsize=1)
def _lane_models_type() -> type:
    """The C ``PumaLaneModels`` (what the lockstep loops read of LANES rows' models: the
    merged coefficients and the friction, lane by lane), of the size the library is built for."""
    lanes, nk = batch.LANES, len(merged_layout()[0])
    return type("_LaneModels", (ctypes.Structure,), {
        "_fields_": [("K", _c_double * (nk * lanes)), ("fr", _c_double * lanes * 6)]})


@functools.lru_cache(maxsize=1)
def _merged_model_type() -> type:
    """The C ``PumaMergedModel`` (what the one-row code reads of a model: its merged
    coefficients, then its Coulomb and viscous friction)."""
    nk = len(merged_layout()[0])
    return type("_MergedModel", (ctypes.Structure,), {
        "_fields_": [("K", _c_double * nk), ("fr", _c_double * 6)]})


def _mirrors() -> tuple:
    """The structs the engine fills, by the C file that defines them, checked at load."""
    return (("puma_batch.c", (("PumaModel", PumaModel), ("PumaLaneModels", _lane_models_type()),
                              ("PumaMergedModel", _merged_model_type()), ("PumaPlantRows", _PlantRows), ("PumaTorqueRows", _TorqueRows))),
            ("puma_wrist.c", (("PumaWristRows", _WristRows),)),
            ("nn_batch.c", (("Rows", _Rows), ("NNRows", _NNRows))))


def _declare(lib: ctypes.CDLL) -> None:
    """Set the entry points' argument types (once per loaded library)."""
    for name, job in (("puma_plant_rows", _PlantRows), ("puma_plant_outputs", _PlantRows),
                      ("puma_torque_rows", _TorqueRows), ("nn_update", _NNRows),
                      ("puma_wrist_rows", _WristRows)):
        fn = getattr(lib, name)
        fn.argtypes, fn.restype = [ctypes.POINTER(job)], None
    for name in ("nn_outputs", "nn_outputs_unfrozen"):
        fn = getattr(lib, name)
        fn.argtypes, fn.restype = [ctypes.POINTER(_NNRows), _c_long], None
    lib.puma_lane_models.argtypes = [ctypes.POINTER(PumaModel), _p_long, _c_long, _p_double]
    lib.puma_lane_models.restype = _c_long
    lib.puma_merged_models.argtypes = [ctypes.POINTER(PumaModel), _c_long, _p_double]
    lib.puma_merged_models.restype = None


def compiled_library():
    """The loaded engine library; raises :class:`BuildError` when it cannot be had."""
    return host_library("blocks_engine", batch.engine_sources(), batch.ENGINE_FILES,
                        mirrors=_mirrors(), declare=_declare)


def model_table(models, batch: int) -> tuple:
    """(ctypes array of the distinct PumaModels, index array of each row's model or None).

    ``models`` is one ArmModel for every row, or a list of ``(rows, ArmModel)`` with ``rows``
    an index array (or None: every row), as the blocks' ``models`` attribute holds them for
    per-row payload and friction.  Each C model is filled with exactly the coefficients the
    numpy path uses, so the two engines differ by round-off only.  Raises ValueError for a
    model the generated evaluation does not cover (a non-PUMA arm whose coefficients are
    non-zero where the PUMA's are structurally zero, or differ where the PUMA's columns are
    equal) or rows left without a model.
    """
    groups = [(None, models)] if not isinstance(models, (list, tuple)) else list(models)
    table = (PumaModel * len(groups))()
    outside = ~coefficient_pattern()
    index = None
    if len(groups) > 1 or groups[0][0] is not None:
        index = np.full(batch, -1, dtype=np.int64 if ctypes.sizeof(_c_long) == 8 else np.int32)
    for i, ((rows, model), m) in enumerate(zip(groups, table)):
        coef = _coefficients(model).all
        if np.any(coef[outside] != 0) or any(not np.array_equal(coef[:, j], coef[:, i])
                                             for j, i in duplicate_columns().items()):
            raise ValueError("this arm model has coefficients the generated C does not evaluate")
        np.ctypeslib.as_array(m.coef)[:] = coef.ravel()
        m.coulomb[:] = [float(v) for v in model.coulomb]
        m.viscous[:] = [float(v) for v in model.viscous]
        if index is not None:
            index[slice(None) if rows is None else np.asarray(rows)] = i
    if index is not None and np.any(index < 0):
        raise ValueError(f"rows {np.flatnonzero(index < 0).tolist()} have no arm model")
    return table, index


def _model_fields(lib, job, models, rows: int) -> list:
    """Set the job's merged models, row index and lockstep tables (the models' coefficients
    merged for the one-row code and lane by lane, once here rather than by the C at every
    call); returns what must stay alive with them."""
    table, index = model_table(models, rows)
    merged = np.empty((len(table), ctypes.sizeof(_merged_model_type()) // 8))  # PumaMergedModel
    lib.puma_merged_models(table, len(table), merged.ctypes.data_as(_p_double))
    job.merged = merged.ctypes.data_as(_p_double)
    if index is not None:
        job.model_of_row = index.ctypes.data_as(_p_long)
    lanes = batch.LANES  # as the library was built with (its sources are keyed by it)
    groups = 1 if index is None else -(-rows // lanes)  # the last group perhaps part full
    tables = np.empty((max(groups, 1), ctypes.sizeof(_lane_models_type()) // 8))  # PumaLaneModels
    done = lib.puma_lane_models(table, job.model_of_row, rows, tables.ctypes.data_as(_p_double))
    if done != groups:  # the C counts its groups from the same rows and lanes: a mismatch is a bug
        raise RuntimeError(f"puma_lane_models filled {done} lockstep groups, expected {groups}")
    job.lanes = tables.ctypes.data_as(_p_double)
    for table_ in (merged, index, tables):  # read only by the kernels: constant data to the C exporter
        if table_ is not None:
            table_.flags.writeable = False
    return [merged, index, tables]


def _rows(view: np.ndarray, width: int, name: str):
    """(pointer, row step in doubles) of a (batch, width) float64 view with unit column step."""
    if view.dtype != np.float64 or view.ndim != 2 or view.shape[1] != width or (
            view.shape[1] > 1 and view.strides[1] != 8) or view.strides[0] % 8:
        raise ValueError(f"{name}: expected a (batch, {width}) float64 row view, got "
                         f"{view.shape} {view.dtype} strides {view.strides}")
    return view.ctypes.data_as(_p_double), view.strides[0] // 8


def _bind_views(job, ctx, names, width: int) -> None:
    """Point the job's ``name`` / ``name_step`` fields at the context's (batch, width) views."""
    for name in names:
        ptr, row_step = _rows(getattr(ctx, name), width, f"{ctx.name}.{name}")
        setattr(job, name, ptr)
        setattr(job, name + "_step", row_step)


def plant_kernels(ctx, models, substeps: int) -> tuple[list, list]:
    """(outputs, update) kernels of :class:`blocks.jung_hsia.arm.PumaPlant` for this run's views;
    ``models`` as for :func:`model_table`."""
    lib = compiled_library()
    job = _PlantRows(rows=ctx.batch, dt=ctx.dt, substeps=substeps)
    keep = _model_fields(lib, job, models, ctx.batch)
    _bind_views(job, ctx, ("x",), 9)
    _bind_views(job, ctx, ("tau", "q", "qd", "qdd"), 3)
    job._keep = (keep, ctx)  # the views and the models must outlive the job
    return [job_call(lib.puma_plant_outputs, job)], [job_call(lib.puma_plant_rows, job)]


def torque_kernel(ctx, models, kp: np.ndarray, kd: np.ndarray) -> list:
    """The outputs kernel of :class:`blocks.jung_hsia.arm.ComputedTorque`; ``models`` as for
    :func:`model_table`, ``kp``, ``kd`` diagonal gains (1/s², 1/s), (3,) or (batch, 3)."""
    lib = compiled_library()
    kp, kd = (np.array(g, dtype=float, order="C")
              for g in np.broadcast_arrays(np.asarray(kp, float), np.asarray(kd, float)))
    if kp.shape not in ((3,), (ctx.batch, 3)):
        raise ValueError(f"gains must have shape (3,) or ({ctx.batch}, 3), got {kp.shape}, {kd.shape}")
    job = _TorqueRows(rows=ctx.batch, kp=kp.ctypes.data_as(_p_double),
                      kd=kd.ctypes.data_as(_p_double), gain_step=0 if kp.ndim == 1 else 3)
    keep = _model_fields(lib, job, models, ctx.batch)
    kp.flags.writeable = kd.flags.writeable = False
    _bind_views(job, ctx, ("q_r", "qd_r", "qdd_r", "q", "qd", "tau"), 3)
    job._keep = (keep, kp, kd, ctx)
    return [job_call(lib.puma_torque_rows, job)]


def wrist_kernel(ctx, model=None) -> list:
    """The outputs kernel of :class:`blocks.jung_hsia.arm.WristPosition` (geometry of ``model``, default
    the nominal PUMA 560, as ``blocks.jung_hsia.robot.wrist_position``)."""
    from ..robot.kinematics import _geometry
    lib = compiled_library()
    a1, a2, a3, d1, z_offset, d4 = (float(v) for v in _geometry(model))
    job = _WristRows(a1=a1, a2=a2, a3=a3, d1=d1, z_offset=z_offset, d4=d4, rows=ctx.batch)
    _bind_views(job, ctx, ("q", "x"), 3)
    job._keep = ctx
    return [job_call(lib.puma_wrist_rows, job)]


class NNJob:
    """The compiled tick of one NNPrefilter in one run: ``outputs(learning)`` and ``update()``
    do what the block's numpy ``outputs`` and ``update`` do, for every row in one call;
    ``unfrozen()`` is ``outputs`` with the learning switch of a network without
    ``freeze_after`` (train, once primed) decided in C, so it needs no time and can be a kernel."""

    def __init__(self, lib, job, keep, train: bool):
        self._job = job
        job._keep = keep  # the arrays the job points into live as long as its kernels
        self._outputs = (job_call(lib.nn_outputs, job, 0), job_call(lib.nn_outputs, job, 1))
        self.unfrozen = job_call(lib.nn_outputs_unfrozen, job, int(train))
        self.update = job_call(lib.nn_update, job)

    def outputs(self, learning: int) -> None:
        """The outputs for all rows, learning this tick where ``learning`` is 1 (else 0)."""
        self._outputs[learning]()


def nn_job(ctx, block, outputs: tuple[str, ...] = ("phi_p", "phi_d", "phi_a"), model=None) -> NNJob | None:
    """The compiled tick of :class:`blocks.jung_hsia.nn.NNPrefilter` ``block`` for this run's context,
    or None where the C does not cover it (very large networks).  Gains, learning rate,
    momentum and input scale are one value for all rows or one per row (a row step of 0 or
    the value's width).  ``outputs`` are the block's output ports in the C's order (φ_p, φ_d,
    φ_a); ``model`` (an ArmModel) makes it the torque compensator's tick, whose one output's
    error goes through that model's inertia at the state ``q_prev`` (n_out = n = 3)."""
    s = block.shape
    if s.n_in > NN_MAX_INPUTS or s.n_hidden > NN_MAX_HIDDEN:
        return None
    lib = compiled_library()
    job = _NNRows(rows=ctx.batch, n=block.joints, n_hidden=s.n_hidden, n_out=s.n_out,
                  sigmoid=int(s.activation == "sigmoid"), literal=int(block.gradient == "literal"))
    keep = [ctx]
    tick = block.tick_parameters(ctx)
    for name in _NN_ROWS:
        value = tick[name]
        if value is None:  # no input scale
            continue
        value = np.asarray(value, dtype=float)
        if name in ("eta", "alpha"):  # a number, or (batch,) one per row
            value = value.reshape(-1, 1)
        value = np.array(np.atleast_2d(value), order="C")  # (1, width) for all, or (batch, width)
        value.flags.writeable = False  # read only by the C: constant data to the C exporter
        keep.append(value)
        setattr(job, name, _Rows(value.ctypes.data_as(_p_double), 0 if len(value) == 1 else value.shape[1]))
    ports = dict(zip(("phi_p", "phi_d", "phi_a"), outputs))
    for name in _NN_PORTS + _NN_STATES + ("q", "q_prev"):
        view = getattr(ctx, ports.get(name, name), None)
        if view is not None:
            ptr, step = _rows(view, view.shape[1], f"{ctx.name}.{name}")
            setattr(job, name, _Rows(ptr, step))
    if model is not None:
        table, _ = model_table(model, 1)
        merged = np.empty(ctypes.sizeof(_merged_model_type()) // 8)  # PumaMergedModel, K first
        lib.puma_merged_models(table, 1, merged.ctypes.data_as(_p_double))
        keep.append(merged)
        job.merged = merged.ctypes.data_as(_p_double)
        job.terms = ctypes.cast(lib.puma_terms_merged, ctypes.c_void_p).value
    for name, width in (("x", s.n_in), ("h", s.n_hidden)):  # the block's scratch: this pass
        ptr, step = _rows(tick[name], width, f"{ctx.name} scratch {name}")
        setattr(job, name, _Rows(ptr, step))
        keep.append(tick[name])  # what the job points into, for the C exporter
    # the update's inputs, per row: whether the outputs learned, g (n_out), delta (n_hidden)
    grad = np.zeros((ctx.batch, 1 + s.n_out + s.n_hidden))
    keep.append(grad)
    job.grad = _Rows(grad.ctypes.data_as(_p_double), grad.shape[1])
    return NNJob(lib, job, keep, block.train)
