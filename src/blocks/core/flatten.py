"""Subsystems flattened away: a diagram used as a block becomes its blocks, named ``sub/block``.

A subsystem ``ctl`` is a diagram whose ``Inport`` blocks are its inputs and whose ``Outport``
blocks are its outputs. When the including diagram is built, its blocks are added under the
names ``ctl/<name>`` (nested subsystems give ``a/b/<name>``), and the ports are taken out: a wire
into input ``ctl.u`` and the inner wires out of ``ctl/u.y`` become wires from the outer driver
straight to the inner blocks, and a wire out of ``ctl.y`` starts where the Outport ``ctl/y`` is
driven inside. The simulator sees one flat diagram: a subsystem costs nothing per tick, and the
feedthrough of each of its ports is that of the chain of blocks inside, so algebraic loops
through it are found, and printed, block by block across the boundary.
"""
from __future__ import annotations

from dataclasses import dataclass

from .errors import DiagramError, SourceLocation

SEP = "/"

INPORT, OUTPORT = "Inport", "Outport"


@dataclass(frozen=True)
class Subsystem:
    """A diagram included as a block: its ``path`` (``ctl``, ``ctl/inner``), the names of its
    Inports and Outports, the file it came from (None from Python) and where it was added."""

    path: str
    inports: tuple[str, ...]
    outports: tuple[str, ...]
    source: str | None = None
    location: SourceLocation | None = None

    def ports_text(self) -> str:
        return (f"inputs: {', '.join(self.inports) or 'none'}; "
                f"outputs: {', '.join(self.outports) or 'none'}")


@dataclass(frozen=True)
class WidthCheck:
    """A port's width that the flattening took out: the signal now in its place must have it."""

    signal: str          # 'block.port' (flat) that replaced the port
    width: int
    port: str            # the subsystem's port, 'ctl.u'
    location: SourceLocation | None


def boundary_ports(blocks) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The (Inport names, Outport names) among ``blocks`` (name -> Block) that are ports of
    the diagram itself, not of a subsystem inside it."""
    inports = tuple(n for n, b in blocks.items() if SEP not in n and b.type_label() == INPORT)
    outports = tuple(n for n, b in blocks.items() if SEP not in n and b.type_label() == OUTPORT)
    return inports, outports


def fresh_copy(block):
    """A new, unconfigured block of the same type and given parameters (a block belongs to one
    diagram, so a subsystem's blocks are copied into the diagram that includes it)."""
    return type(block)(**block._given_params)


class Flattening:
    """The ports of every subsystem of one diagram, and the wires with those ports taken out.

    ``wires``: (src_block, src_port, dst_block, dst_port, location) with flat block names, some
    of whose ends are subsystem ports (``ctl.u``, ``ctl.y``) or their Inport and Outport blocks
    (``ctl/u.y``, ``ctl/y.u``)."""

    def __init__(self, subsystems: dict[str, Subsystem], blocks):
        self.subsystems = subsystems
        self.blocks = blocks
        # a port's two names: its outside (ctl.u / ctl.y) and its inside (ctl/u.y / ctl/y.u)
        self._inputs = {(s.path, p) for s in subsystems.values() for p in s.inports}
        self._outputs = {(s.path, p) for s in subsystems.values() for p in s.outports}
        self.port_blocks = {f"{path}{SEP}{p}" for path, p in self._inputs | self._outputs}
        self._driver: dict[tuple[str, str], tuple[tuple[str, str], object]] = {}
        #: the subsystem ports ('ctl.q', inner first) a flat wire's value crossed on its way to
        #: an input ('block.port') or a subsystem output ('ctl.tau'); set by :meth:`wires`
        self.crossings: dict[str, tuple[str, ...]] = {}

    def _boundary_dst(self, block: str, port: str) -> tuple[str, str] | None:
        """The port that a wire into (block, port) drives, if it is a subsystem port."""
        if (block, port) in self._inputs:
            return block, port
        parent, _, name = block.rpartition(SEP)
        if parent and (parent, name) in self._outputs and port == "u":
            return parent, name
        if block in self.subsystems:
            sub = self.subsystems[block]
            raise DiagramError(f"subsystem '{block}' has no input '{port}' ({sub.ports_text()})",
                               block=block, port=port)
        return None

    def _boundary_src(self, block: str, port: str) -> tuple[str, str] | None:
        """The port whose value (block, port) is, if it is a subsystem port."""
        if (block, port) in self._outputs:
            return block, port
        parent, _, name = block.rpartition(SEP)
        if parent and (parent, name) in self._inputs and port == "y":
            return parent, name
        if block in self.subsystems:
            sub = self.subsystems[block]
            raise DiagramError(f"subsystem '{block}' has no output '{port}' ({sub.ports_text()})",
                               block=block, port=port)
        return None

    def wires(self, wires) -> list[tuple]:
        """The wires with every subsystem port taken out (see the module doc)."""
        kept = []
        for w in wires:
            src_block, src_port, dst_block, dst_port, location = w
            try:
                port = self._boundary_dst(dst_block, dst_port)
            except DiagramError as exc:
                raise exc.at(location) from None
            if port is None:
                kept.append(w)
                continue
            if port in self._driver:
                (first, first_loc) = self._driver[port]
                raise DiagramError(f"{self._port_text(port)} has two drivers: "
                                   f"'{first[0]}.{first[1]}' (at {first_loc}) and "
                                   f"'{src_block}.{src_port}'", block=port[0], port=port[1],
                                   location=location)
            self._driver[port] = ((src_block, src_port), location)
        for path, name in sorted(self._inputs | self._outputs):
            if (path, name) not in self._driver:
                sub = self.subsystems[path]
                inner = f"{path}{SEP}{name}"
                text = (f"input of subsystem '{path}' has no driver (wire something to "
                        f"'{path}.{name}')" if (path, name) in self._inputs else
                        f"the Outport '{inner}' of subsystem '{path}' has no driver inside it "
                        f"(wire something to '{inner}.u')")
                where = sub.location if (path, name) in self._inputs else getattr(
                    self.blocks.get(inner), "location", sub.location)
                raise DiagramError(text, block=path, port=name, location=where)
        out = []
        for src_block, src_port, dst_block, dst_port, location in kept:
            try:
                src, crossed = self._resolve_crossing(src_block, src_port)
            except DiagramError as exc:
                raise exc.at(location) from None
            if crossed:
                self.crossings[f"{dst_block}.{dst_port}"] = crossed
            out.append((src[0], src[1], dst_block, dst_port, location))
        for path, name in sorted(self._outputs):
            crossed = self._resolve_crossing(path, name)[1]
            self.crossings[f"{path}.{name}"] = crossed
        return out

    def _port_text(self, port: tuple[str, str]) -> str:
        kind = "input" if port in self._inputs else "output"
        return f"{kind} '{port[1]}' of subsystem '{port[0]}'"

    def resolve(self, block: str, port: str) -> tuple[str, str]:
        """The flat output that (block, port) is: itself, or what drives the subsystem port
        it names, followed through any depth of nesting."""
        return self._resolve_crossing(block, port)[0]

    def _resolve_crossing(self, block: str, port: str) -> tuple[tuple[str, str], tuple[str, ...]]:
        """:meth:`resolve`, and the subsystem ports ('ctl.q') it followed, in order."""
        seen = []
        node = (block, port)
        while True:
            boundary = self._boundary_src(*node)
            if boundary is None:
                return node, tuple(f"{b}.{p}" for b, p in seen)
            if boundary in seen:
                chain = " -> ".join(f"{b}.{p}" for b, p in seen + [boundary])
                raise DiagramError(f"algebraic loop through subsystem ports alone: {chain}",
                                   block=boundary[0], port=boundary[1])
            seen.append(boundary)
            node = self._driver[boundary][0]

    def resolve_input(self, block: str, port: str) -> tuple[str, str] | None:
        """What drives subsystem input (block, port), flat; None if it is no subsystem input."""
        if (block, port) not in self._inputs:
            return None
        return self.resolve(block + SEP + port, "y")

    def width_checks(self) -> list[WidthCheck]:
        """The widths the Inports and Outports taken out declared, on the signals now in
        their place."""
        checks = []
        ports = [(s.path, p) for s in self.subsystems.values() for p in s.inports + s.outports]
        for path, name in ports:  # inputs first: a wrong driver is named before what follows
            blk = self.blocks[f"{path}{SEP}{name}"]
            width = blk.width
            if width is None:
                continue
            src, location = self._driver[(path, name)]
            signal = "{}.{}".format(*self.resolve(*src))
            checks.append(WidthCheck(signal, int(width), f"{path}.{name}", location))
        return checks


def hierarchy_lines(subsystems: dict[str, Subsystem], blocks) -> list[str]:
    """The tree of subsystems and their blocks, for `blocks check`: one line per subsystem,
    indented by depth, with the file it came from and its ports."""
    lines = []
    for path in sorted(subsystems):
        sub = subsystems[path]
        depth = path.count(SEP)
        inner = [n[len(path) + 1:] for n in list(blocks) + sorted(subsystems)
                 if n.startswith(path + SEP) and SEP not in n[len(path) + 1:]]
        source = f" from {sub.source}" if sub.source else " (from Python)"
        lines.append(f"{'  ' * (depth + 1)}{path}{source}: {sub.ports_text()}; "
                     f"blocks: {', '.join(inner) or 'none'}")
    return lines
