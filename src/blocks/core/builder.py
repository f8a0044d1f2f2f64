"""Wiring blocks: the builder of a :class:`~blocks.core.diagram.Diagram`.

:class:`DiagramBuilder` collects named blocks (and built diagrams, as subsystems) and wires
``src.port -> dst.port``; :meth:`DiagramBuilder.build` hands them to
:class:`~blocks.core.diagram.Diagram`, which checks everything (ports, widths, drivers, algebraic
loops) and fixes the execution order. A builder builds once, as Drake's.
"""
from __future__ import annotations

from typing import Any, Iterable, Mapping, Sequence

from .block import Block
from .diagram import _PATH, Diagram, Wire, split_signal
from .errors import DiagramError, SourceLocation
from .flatten import SEP, Subsystem, boundary_ports, fresh_copy
from .settings import check_batch, check_seed, steps_for
from .solver import check_solver


class DiagramBuilder:
    """Collects blocks and wires, then builds a checked :class:`~blocks.core.diagram.Diagram`.

    >>> b = DiagramBuilder(T=0.01)
    >>> b.add("src", Constant(value=[1.0]))   # doctest: +SKIP
    >>> b.connect("src.y", "gain.u")           # doctest: +SKIP
    """

    def __init__(self, T: float, *, name: str = "diagram", source: str | None = None,
                 duration: float | None = None, seed: int | Sequence[int] = 0,
                 batch: int | None = None,
                 texts: Mapping[str, str] | None = None, overrides: Iterable[str] = (),
                 spec: Any = None, solver: Any = None):
        """``T``: base sample time (s). ``duration`` (s), ``seed`` and ``batch`` are the run
        settings :class:`~blocks.core.simulator.Simulator` uses when not told otherwise
        (``batch`` defaults to the number of seeds given, else 1). ``solver`` integrates the
        continuous states, if any (:func:`~blocks.core.solver.check_solver`: a Solver, a
        method name or a mapping of its settings; default RK45 at rtol 1e-8, atol 1e-10).
        ``texts`` (file -> text), ``overrides`` and ``spec`` record where a diagram read from
        files came from (set by :mod:`blocks.io`)."""
        if not isinstance(T, (int, float)) or isinstance(T, bool) or not 0 < T < float("inf"):
            raise DiagramError(f"sample time T must be a positive number of seconds, got {T!r}")
        self.T = float(T)
        self.name = name
        self.source = source
        if batch is None:
            batch = len(seed) if isinstance(seed, (list, tuple)) else 1
        self.batch = check_batch(batch)
        self.seed = check_seed(seed, self.batch)
        if duration is not None:
            steps_for(duration, self.T)
            duration = float(duration)
        self.duration = duration
        self.solver = check_solver(solver)
        self.texts = dict(texts or {})
        self.overrides = tuple(overrides)
        self.spec = spec
        self.blocks: dict[str, Block] = {}
        self.wires: list[Wire] = []
        # the same wires as written, subsystem ports kept (an included Diagram's as it had
        # them): what a drawing shows of its subsystems
        self.written_wires: list[Wire] = []
        self.recorded: list[tuple[str, SourceLocation | None]] = []
        self.limits: dict[str, tuple[float, SourceLocation | None]] = {}
        # subsystems whose ports this builder takes out when it builds, and every subsystem
        # (those of included diagrams too), for the hierarchy `blocks check` prints
        self._ports: dict[str, Subsystem] = {}
        self.subsystems: dict[str, Subsystem] = {}
        self.aliases: dict[str, str] = {}  # 'ctl.y' of an included Diagram -> its flat signal
        self.crossings: dict[str, tuple[str, ...]] = {}  # an included Diagram's, renamed
        self._built: str | None = None  # the name of the diagram built, once built

    def _check_open(self, what: str) -> None:
        if self._built is not None:
            raise DiagramError(f"cannot {what}: this DiagramBuilder already built diagram "
                               f"'{self._built}', which its blocks belong to; a builder builds "
                               f"one diagram (as Drake's), so make a new DiagramBuilder with new "
                               f"blocks")

    def add(self, name: str, block: "Block | Diagram", *, location: SourceLocation | None = None,
            param_locations: dict[str, SourceLocation] | None = None) -> "Block | Diagram":
        """Add ``block`` under ``name``; checks its parameters and declares its ports now.

        ``block`` may be a built :class:`~blocks.core.diagram.Diagram`: it is added as a
        subsystem (a copy of its blocks, named ``name/<block>``; its ``Inport`` and ``Outport``
        blocks are the ports ``name.<port>``, see :mod:`blocks.core.flatten`). Its record,
        limits and run settings are its own runs'; it must have this diagram's T."""
        self._check_open("add a block")
        if not isinstance(name, str) or not _PATH.match(name):
            raise DiagramError(f"block names must be identifiers (or paths 'sub/name' of "
                               f"identifiers), got {name!r}", location=location)
        if name in self.blocks or name in self.subsystems:
            raise DiagramError("a block of this name already exists", block=name, location=location)
        if isinstance(block, Diagram):
            self._add_diagram(name, block, location)
            return block
        if not isinstance(block, Block):
            raise DiagramError(f"expected a Block instance or a Diagram, got "
                               f"{type(block).__name__}", block=name, location=location)
        owner = getattr(block, "_owner", None)
        if owner is not None:
            raise DiagramError(f"this {block.type_label()} instance already belongs to "
                               f"{owner} as '{block.name}'; a block belongs to one diagram, so "
                               f"make a new one", block=name, location=location)
        block._configure(name, location, param_locations, sample_time=self.T,
                         batch=self.batch)
        block._owner = f"diagram '{self.name}'"
        self.blocks[name] = block
        return block

    def _add_diagram(self, name: str, diagram: "Diagram", location) -> None:
        if diagram.T != self.T:
            raise DiagramError(f"this subsystem was built with T = {diagram.T:g} s, the diagram "
                               f"runs at T = {self.T:g} s; build it with the same T",
                               block=name, location=location)
        inports, outports = boundary_ports(diagram.blocks)
        self.declare_subsystem(Subsystem(name, inports, outports, diagram.source, location))
        for path, sub in diagram.subsystems.items():
            self.subsystems[f"{name}{SEP}{path}"] = Subsystem(
                f"{name}{SEP}{path}", sub.inports, sub.outports, sub.source, sub.location)
        for alias, signal in diagram.aliases.items():
            self.aliases[f"{name}{SEP}{alias}"] = f"{name}{SEP}{signal}"
        for where, ports in diagram.crossings.items():
            self.crossings[f"{name}{SEP}{where}"] = tuple(f"{name}{SEP}{p}" for p in ports)
        for bname, blk in diagram.blocks.items():
            self.add(f"{name}{SEP}{bname}", fresh_copy(blk), location=blk.location,
                     param_locations=blk.param_locations)
        for w in diagram.wires:
            self.wires.append(Wire(f"{name}{SEP}{w.src_block}", w.src_port,
                                   f"{name}{SEP}{w.dst_block}", w.dst_port, w.location))
        for w in diagram.written_wires:
            self.written_wires.append(Wire(f"{name}{SEP}{w.src_block}", w.src_port,
                                           f"{name}{SEP}{w.dst_block}", w.dst_port, w.location))

    def declare_subsystem(self, subsystem: Subsystem) -> None:
        """Say that the blocks named ``subsystem.path/<port>`` (added, or to be added) are the
        subsystem's Inports and Outports, to be taken out when the diagram is built (for
        :mod:`blocks.io`, which adds a subsystem file's blocks itself)."""
        self._check_open("add a subsystem")
        if subsystem.path in self.blocks or subsystem.path in self.subsystems:
            raise DiagramError("a block of this name already exists", block=subsystem.path,
                               location=subsystem.location)
        self._ports[subsystem.path] = subsystem
        self.subsystems[subsystem.path] = subsystem

    def connect(self, src: str, dst: str, *, location: SourceLocation | None = None) -> None:
        """Wire output ``src`` ('block.port') to input ``dst`` ('block.port')."""
        self._check_open("connect")
        sb, sp = split_signal(src, location, "wire source")
        db, dp = split_signal(dst, location, "wire destination")
        if sp is None or dp is None:
            raise DiagramError(f"a wire needs 'block.port' at both ends, got '{src} -> {dst}'",
                               location=location)
        self.wires.append(Wire(sb, sp, db, dp, location))
        self.written_wires.append(self.wires[-1])

    def record(self, *signals: str, location: SourceLocation | None = None) -> None:
        """Record signals ('block.port', 'block.state' or 'block' for all its outputs)."""
        self._check_open("record")
        for s in signals:
            self.recorded.append((s, location))

    def limit(self, signal: str, bound: float, *, location: SourceLocation | None = None) -> None:
        """Stop the run with a DivergenceError when any element of ``signal``, in absolute value, exceeds ``bound``."""
        self._check_open("set a limit")
        if isinstance(bound, bool) or not isinstance(bound, (int, float)) or not bound > 0:
            raise DiagramError(f"a limit must be a positive number, got {bound!r}",
                               port=signal, location=location)
        self.limits[signal] = (float(bound), location)

    def build(self) -> "Diagram":
        """Check the whole graph and fix the execution order. Raises :class:`DiagramError`.

        A builder builds once, as Drake's DiagramBuilder: the blocks belong to the diagram
        built, so a second ``build()``, or ``add``/``connect``/``record``/``limit`` after it,
        is a DiagramError (make a new builder, with new blocks, for another diagram). A build
        that fails leaves the builder open, to be fixed and built."""
        return Diagram(self)


def build(T: float, blocks: dict[str, Block], wires: Iterable[str], record: Iterable[str] = (),
          *, name: str = "diagram") -> Diagram:
    """Functional shortcut: ``build(0.01, {"g": Gain(K=2), ...}, ["src.y -> g.u"])``."""
    b = DiagramBuilder(T, name=name)
    for bname, blk in blocks.items():
        b.add(bname, blk)
    for w in wires:
        src, _, dst = str(w).partition("->")
        for d in dst.split(","):
            b.connect(src.strip(), d.strip())
    if record:
        b.record(*record)
    return b.build()


__all__ = ["DiagramBuilder", "build"]
