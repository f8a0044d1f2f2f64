"""Engines: which implementation of each block a run uses, and which loop runs its plan.

Core knows one engine, ``numpy``: every block's own methods and kernels, the reference. Other
engines register themselves (:func:`register_engine`; :mod:`blocks.codegen` registers
``compiled``) with a test of whether they can run here and, optionally, a loop backend that
runs whole chunks of a plan (:mod:`blocks.core.loops`). A block type gets an engine's
implementation by registration, as Drake declares scalar conversions, not by importing it::

    @implementation(PumaPlant, "compiled")
    def compiled_plant(block, ctx):
        return [outputs_kernel], [update_kernel]     # or None: not for this configuration

A run asks for an engine by name, or ``auto`` (the default): every block with an implementation
for an available engine runs it (engines in the order they registered), every other block its
numpy code. ``numpy`` gives the same numbers on every machine; the others agree with it to
round-off, which a chaotic run amplifies.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import Callable

from .errors import DiagramError

__all__ = ["NUMPY", "AUTO", "Engine", "AtTime", "register_engine", "engine_names",
           "check_engine", "engine_help", "implementation", "implementation_for", "offered_engines",
           "engine_that_runs", "candidate_engines", "prepare_engines", "usable_implementation",
           "check_integrates", "keeps_methods", "owner_of", "own_parts"]

NUMPY, AUTO = "numpy", "auto"


@dataclass(frozen=True)
class Engine:
    """An engine: ``doc`` one line on what it runs (``--engine``'s help); ``unavailable()`` says in one line why it cannot run on this machine (None
    when it can; called often, so cache it); ``loop(plan, arena, recorder)`` gives a loop
    backend for a plan it can run wholly, or None (:class:`blocks.core.loops.LoopBackend`);
    ``prepare()`` readies what its runs need (a build) before threads start; ``notice(why)``
    says on stderr, in one line and once per process, that a run asking for it by name runs
    numpy instead (default: core's own line)."""

    name: str
    doc: str
    unavailable: Callable[[], str | None]
    loop: Callable | None = None
    prepare: Callable[[], None] | None = None
    notice: Callable[[str], None] | None = None
    #: ``integrates(plan)``: why its loop cannot run the hybrid ``plan`` (continuous states
    #: integrated between ticks), in one line naming the blocks, or None (it can). A run
    #: asking for the engine by name is refused with that line; None here: it integrates no
    #: hybrid plan. ``auto`` runs such plans on numpy's loop where the engine's loop cannot.
    integrates: Callable | None = None


@dataclass(frozen=True)
class AtTime:
    """A step of an implementation that reads the tick's time: ``fn(t)`` (t in s), where a
    kernel takes no argument."""

    fn: Callable[[float], None]


@dataclass
class _Implementation:
    make: Callable
    prepare: Callable[[], None] | None = None
    unavailable: Callable[[], str | None] | None = None


_ENGINES: dict[str, Engine] = {NUMPY: Engine(NUMPY, "every block's own numpy code (the reference: the "
                                                    "same numbers on every machine)",
                                             lambda: None)}
_IMPLEMENTATIONS: dict[tuple[type, str], _Implementation] = {}
_NOTICED: set[str] = set()  # engines whose unavailability was noticed on stderr


def register_engine(engine: Engine) -> Engine:
    """Make ``engine`` available to runs under its name (once; a second registration of the
    same name replaces the first, as a reloaded module does)."""
    if engine.name in (AUTO, NUMPY):
        raise ValueError(f"'{engine.name}' is not a name an engine can register")
    _ENGINES[engine.name] = engine
    return engine


def engine_names() -> tuple[str, ...]:
    """What a run may ask for: ``auto``, ``numpy`` and every registered engine."""
    return (AUTO, *_ENGINES)


def engine_help() -> str:
    """One line per choice of :func:`engine_names`, for a command's help."""
    lines = [f"{AUTO}: an available engine's implementation where a block has one, numpy elsewhere"]
    return "; ".join(lines + [f"{name}: {engine.doc}" for name, engine in _ENGINES.items()])


def check_engine(name: str) -> str:
    """``name`` if a run may ask for it, else a DiagramError listing the choices."""
    if name not in engine_names():
        raise DiagramError(f"engine must be one of {', '.join(engine_names())}, got {name!r}")
    return name


def implementation(block_type: type, engine: str, *, prepare: Callable[[], None] | None = None,
                   unavailable: Callable[[], str | None] | None = None):
    """Decorator: ``make(block, ctx)`` is ``block_type``'s implementation on ``engine``.

    Called once per run, after the block's ``init``, it returns ``(outputs, update)``: each a
    list of zero-argument kernels, an :class:`AtTime` step, or None (that part stays the
    block's numpy code), computing what the block's methods compute. It returns None for a
    configuration it does not cover (the block runs its numpy code). ``unavailable()`` says in
    one line why it cannot run on this machine (None: it can), beyond its engine's own test;
    ``prepare()`` readies what it needs (a build) before a sweep's threads start. Subclasses
    inherit it."""
    def decorate(make: Callable) -> Callable:
        _IMPLEMENTATIONS[(block_type, engine)] = _Implementation(make, prepare, unavailable)
        return make
    return decorate


def keeps_methods(block_type: type, owner: type, *methods: str) -> bool:
    """True when ``block_type`` (a Block class) does not define any of ``methods`` anew below
    ``owner``, the class whose fast path or registered implementation stands for them: a
    subclass that writes its own ``outputs`` (or ``update``, ``derivatives``) runs its own code,
    never the kernels or the C its base class gave for the base's methods."""
    for name in methods:
        for klass in block_type.__mro__:
            if klass is owner:
                break
            if name in vars(klass):
                return False
    return True


def owner_of(block_type: type, attribute: str) -> type:
    """The class in ``block_type``'s MRO that defines ``attribute``."""
    return next(k for k in block_type.__mro__ if attribute in vars(k))


def own_parts(blk, fast_path: str, ctx) -> tuple:
    """``(outputs, update)`` of ``blk``'s fast path ``fast_path`` (``"kernels"``,
    ``"tick_ops"``) called with ``ctx``, each part kept only where the block's class does not
    define that method anew below the class that wrote the fast path: a subclass with its own
    ``outputs`` runs them, not its base's kernels or operations."""
    outputs, update = getattr(blk, fast_path)(ctx)
    owner = owner_of(type(blk), fast_path)
    return (outputs if keeps_methods(type(blk), owner, "outputs") else None,
            update if keeps_methods(type(blk), owner, "update") else None)


#: the methods a registered implementation stands for
_IMPLEMENTED = ("outputs", "update", "derivatives")


def _entry(block, engine: str) -> _Implementation | None:
    block_type = block if isinstance(block, type) else type(block)
    for cls in block_type.__mro__:
        found = _IMPLEMENTATIONS.get((cls, engine))
        if found is not None:
            # a subclass with methods of its own runs them, not its base's implementation
            return found if keeps_methods(block_type, cls, *_IMPLEMENTED) else None
    return None


def implementation_for(block, engine: str) -> Callable | None:
    """The implementation of ``block``'s type (or of the nearest base class) on ``engine``;
    ``block`` may be a block or a block type."""
    found = _entry(block, engine)
    return None if found is None else found.make


def usable_implementation(block, engine: str, *, notice: bool) -> Callable | None:
    """The implementation of ``block`` on the available ``engine`` if it can run here too (see
    :func:`implementation`); where it cannot, None, with the engine's one-line notice when
    ``notice`` (a run that asked for the engine by name)."""
    found = _entry(block, engine)
    if found is None:
        return None
    why = found.unavailable() if found.unavailable is not None else None
    if why is not None:
        if notice:
            _notice(_ENGINES[engine], why)
        return None
    return found.make


def offered_engines(block) -> tuple[str, ...]:
    """The registered engines other than numpy with an implementation of ``block``."""
    return tuple(e for e in _ENGINES if e != NUMPY and implementation_for(block, e) is not None)


def _why_not(name: str) -> str | None:
    return _ENGINES[name].unavailable()


def engine_that_runs(requested: str, block_types=None) -> str:
    """The engine a run asking for ``requested`` runs on here: ``numpy``, or the engine asked
    for (for ``auto``: the first available one that implements one of ``block_types``, or the
    first available one when they are not given) where it and the implementations of
    ``block_types`` it has can run here, or ``mixed`` where only some of those can (the rest
    runs numpy). Run caches and sweep chunks key on it, so a numpy fallback is never served as
    a compiled run, nor the reverse; which block runs which implementation then follows from
    the diagram and the code, which the keys hold too."""
    candidates = candidate_engines(check_engine(requested), notice=False)
    if block_types is None:
        return candidates[0] if candidates else NUMPY
    for name in candidates:
        entries = [e for e in (_entry(t, name) for t in block_types) if e is not None]
        if not entries and requested == AUTO and len(candidates) > 1:
            continue
        usable = [e.unavailable is None or e.unavailable() is None for e in entries]
        return name if all(usable) else "mixed"
    return NUMPY


def candidate_engines(requested: str, *, notice: bool = True) -> list[str]:
    """The available engines other than numpy a run asking for ``requested`` may use, in the
    order of preference. An engine asked for by name that is unavailable is dropped with a
    one-line notice on stderr (once per process, when ``notice``); ``auto`` drops them
    silently (the results' metadata say what ran)."""
    if requested == NUMPY:
        return []
    names = [n for n in _ENGINES if n != NUMPY] if requested == AUTO else [requested]
    found = []
    for name in names:
        why = _why_not(name)
        if why is None:
            found.append(name)
        elif notice and requested != AUTO:
            _notice(_ENGINES[name], why)
    return found


def _notice(engine: Engine, why: str) -> None:
    if engine.notice is not None:
        engine.notice(why)
    elif engine.name not in _NOTICED:
        _NOTICED.add(engine.name)
        print(f"blocks: {engine.name} engine unavailable, using numpy ({why})", file=sys.stderr)


def prepare_engines(block_types, requested: str) -> None:
    """Ready the engines a run asking for ``requested`` would use for blocks of
    ``block_types`` before threads start (a first build inside them would hold every other
    thread's first use, and a Ctrl-C, until the compiler is done): each engine's and each
    used implementation's ``prepare``. Failures are left to the run, which falls back as it
    always does."""
    for name in candidate_engines(requested, notice=False):
        steps = [_ENGINES[name].prepare]
        for block_type in block_types:
            found = _entry(block_type, name)
            steps.append(found and found.prepare)
        for prepare in dict.fromkeys(s for s in steps if s is not None):
            try:
                prepare()
            except Exception:  # the run meets the same failure and falls back, with its notice
                pass


def check_integrates(requested: str, plan) -> None:
    """A DiagramError if a run asking for engine ``requested`` by name cannot run the hybrid
    ``plan`` (an :class:`~blocks.core.plan.ExecutionPlan` with continuous states) on its own
    loop; ``auto`` and ``numpy`` always can (numpy's loop integrates), and so can an engine
    that is unavailable here (the run is numpy's, with the engine's notice)."""
    if requested in (AUTO, NUMPY):
        return
    engine = _ENGINES[requested]
    if engine.unavailable() is not None:
        return
    blocks = [b for b, *_ in plan.integration.states] if plan.integration else []
    why = (engine.integrates(plan) if engine.integrates is not None else
           f"it cannot integrate continuous states (blocks {', '.join(blocks)} have them)")
    if why is None:
        return
    raise DiagramError(f"the {requested} engine cannot run this hybrid diagram: {why}; run with "
                       f"engine 'auto' (numpy's loop integrates, with the {requested} "
                       f"implementations where they exist) or 'numpy'")


def loop_of(name: str) -> Callable | None:
    """The loop backend factory of engine ``name`` (None: it has none)."""
    return _ENGINES[name].loop
