"""C for the compiled engine: the native tick loop, the C of blocks' tick operations, the build.

Importing this package registers the ``compiled`` engine with core (:mod:`blocks.core.engines`):
its loop backend is :mod:`blocks.codegen.runner` (whole chunks of ticks in one C call, where
every step of a plan has a native form; a hybrid plan's rk4 integration too,
:mod:`blocks.codegen.hybrid`), the operations blocks describe their ticks with
(:mod:`blocks.core.ops`) are C in :mod:`blocks.codegen.native_kernels`, and
:mod:`blocks.codegen.build` compiles C sources (real ``.c``/``.h`` files in the package, read by
:mod:`blocks.codegen.csource`) into a private cache and loads them with ctypes. Blocks get
compiled implementations by registering them (``@implementation(Block, "compiled")``).
"""
from __future__ import annotations

from ..core import engines
from .build import BuildError, fallback_notice

__all__ = ["COMPILED", "unavailable"]

COMPILED = "compiled"


def unavailable() -> str | None:
    """Why the compiled engine cannot run here (its C cannot be built or loaded), or None. Its
    native loop is one more library, which a run does without (the kernels then run from the
    Python loop, with a notice of its own)."""
    from .native_kernels import kernel_library
    try:
        kernel_library()
    except BuildError as exc:
        return str(exc)
    return None


def _prepare() -> None:
    from .runner import runner_library
    if unavailable() is None:
        try:
            runner_library()
        except BuildError:  # the run says so, and keeps the Python loop
            pass


def _native_loop(plan, arena, recorder):
    from .runner import native_loop
    return native_loop(plan, arena, recorder)


def _integrates(plan) -> str | None:
    from .hybrid import why_not_compiled
    return why_not_compiled(plan)


def _notice(why: str) -> None:
    fallback_notice("compiled engine", "using numpy", why)


engines.register_engine(engines.Engine(
    COMPILED, "as auto, with a one-line notice where the C cannot be had (built with $CC at "
    "first use; a native tick loop where every step has C)", unavailable, loop=_native_loop, prepare=_prepare,
    notice=_notice, integrates=_integrates))
