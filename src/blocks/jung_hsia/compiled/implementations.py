"""The study's blocks on the compiled engine: their C, registered as implementations.

Each returns the block's kernels for one run (all batch rows in one C call), or None where the
C does not cover the configuration (the block then runs its numpy code); where the C cannot be
built, core runs the numpy code (with a one-line notice when the run asked for ``compiled``). The C computes what the numpy code does, to
round-off (tests/jung_hsia/compiled/test_engine.py: 1e-12 over whole runs).
"""
from __future__ import annotations

from blocks.codegen.build import BuildError
from blocks.core.engines import AtTime, implementation

from ..arm import ComputedTorque, PumaPlant, WristPosition
from ..nn.block import NNPrefilter
from ..nn.torque import NNTorqueCompensator
from .engine import compiled_library, nn_job, plant_kernels, torque_kernel, wrist_kernel

__all__ = ["compiled_plant", "compiled_torque", "compiled_wrist", "compiled_nn", "compiled_torque_nn"]


def _unavailable() -> str | None:
    """Why the study's C cannot be had here (its build failed), or None."""
    try:
        compiled_library()
    except BuildError as exc:
        return str(exc)
    return None


def _models(block):
    return getattr(block, "models", None) or block.model  # per-row models, if any


@implementation(PumaPlant, "compiled", prepare=_unavailable, unavailable=_unavailable)
def compiled_plant(block: PumaPlant, ctx):
    """The generated C of the same model: RK4 substeps and the outputs, all rows."""
    return plant_kernels(ctx, _models(block), block.substeps)


@implementation(ComputedTorque, "compiled", prepare=_unavailable, unavailable=_unavailable)
def compiled_torque(block: ComputedTorque, ctx):
    """The computed-torque law on the nominal model in C, all rows."""
    return torque_kernel(ctx, _models(block), block.kp, block.kd), None


@implementation(WristPosition, "compiled", prepare=_unavailable, unavailable=_unavailable)
def compiled_wrist(block: WristPosition, ctx):
    """The wrist-centre forward kinematics in C, all rows."""
    return wrist_kernel(ctx), None


@implementation(NNPrefilter, "compiled", prepare=_unavailable, unavailable=_unavailable)
def compiled_nn(block: NNPrefilter, ctx):
    """The NN's tick in C, one call for all rows; None for networks larger than the C's
    bounds. With ``freeze_after`` the learning switch depends on t, so the outputs step reads
    the time and hands the switch to the C."""
    return _nn_kernels(block, ctx, nn_job(ctx, block))


@implementation(NNTorqueCompensator, "compiled", prepare=_unavailable, unavailable=_unavailable)
def compiled_torque_nn(block: NNTorqueCompensator, ctx):
    """The torque compensator's tick in C: the prefilter's network with one output, τ, whose
    error goes through the nominal inertia (the engine's own puma_terms_merged)."""
    return _nn_kernels(block, ctx, nn_job(ctx, block, outputs=("tau",), model=block.model))


def _nn_kernels(block, ctx, job):
    if job is None:
        return None
    if block.freeze_after is None:
        return [job.unfrozen], [job.update]
    return AtTime(lambda t: job.outputs(1 if block.learning(t, ctx) else 0)), [job.update]
