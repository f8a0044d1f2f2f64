"""A subsystem cut out of the diagram that includes it, as a diagram of its own (for
``blocks export-c --subsystem PATH`` and ``blocks export-fmu diagram --subsystem PATH``).

Subsystems are flattened when a diagram is built (:mod:`blocks.core.flatten`): what is left of
the subsystem ``ctl`` are its blocks, ``ctl/<name>``, with the parameter values the including
diagram gave them, and the wires between them. The cut takes those blocks (fresh copies, under
the same names, so that a block's random streams, keyed by its name, are the ones it draws in
the including diagram) and their wires, and puts the subsystem's boundary back: an ``Inport``
block per input of the subsystem, named after it (what the including diagram wired to
``ctl.q`` is now set from outside as the input ``q``) and an ``Outport`` per output (``ctl.tau``
becomes the output ``tau``). Driven by the same inputs, the cut computes, tick by tick, what the
subsystem computes inside the including diagram. The including diagram's limits on signals
inside the subsystem are kept; its T, seed and duration are the cut's.
"""
from __future__ import annotations

from .builder import DiagramBuilder
from .diagram import Diagram
from .errors import DiagramError
from .flatten import SEP, fresh_copy

__all__ = ["cut_subsystem"]


def _known(diagram: Diagram) -> str:
    paths = sorted(diagram.subsystems)
    return (f"its subsystems: {', '.join(paths)}" if paths else
            f"the diagram '{diagram.name}' has no subsystems")


def _port_of(diagram: Diagram, path: str, where: str, inports) -> str | None:
    """The input of subsystem ``path`` that the value reaching ``where`` (an input
    'block.port', or a subsystem output 'path.port') came through, if any."""
    for crossed in diagram.crossings.get(where, ()):
        sub, _, port = crossed.rpartition(".")
        if sub == path and port in inports:
            return port
    return None


def cut_subsystem(diagram: Diagram, path: str, *, name: str | None = None) -> Diagram:
    """The subsystem at ``path`` (``ctl``, ``ctl/inner``) of the built ``diagram``, as a built
    diagram whose Inports are the subsystem's inputs and whose Outports are its outputs (see the
    module doc). ``name``: the new diagram's name (default: ``path`` with '/' as '_').

    Raises
    ------
    DiagramError
        One line: ``path`` is no subsystem of ``diagram`` (naming those it has), or a block
        inside it reads a signal from outside other than through its ports.
    """
    from ..library import Inport, Outport  # the boundary's block types (the toolkit's own)

    path = str(path).strip().strip(SEP)
    if path not in diagram.subsystems:
        raise DiagramError(f"--subsystem {path}: no subsystem '{path}' in the diagram "
                           f"'{diagram.name}'; {_known(diagram)}")
    sub = diagram.subsystems[path]
    prefix = path + SEP
    inside = [b for b in diagram.blocks if b.startswith(prefix)]
    if not inside:
        raise DiagramError(f"--subsystem {path}: the subsystem '{path}' has no blocks")
    b = DiagramBuilder(T=diagram.T, name=name or path.replace(SEP, "_"), source=diagram.source,
                       duration=diagram.duration, seed=diagram.seed, solver=diagram.solver)
    for port in sub.inports:
        width = diagram.widths[diagram.aliases[f"{path}.{port}"]]
        b.add(port, Inport(width=width), location=sub.location)
    for bname in inside:
        blk = diagram.blocks[bname]
        b.add(bname, fresh_copy(blk), location=blk.location, param_locations=blk.param_locations)
    for w in diagram.wires:
        if not w.dst_block.startswith(prefix):
            continue
        src = f"{w.src_block}.{w.src_port}"
        if not w.src_block.startswith(prefix):
            port = _port_of(diagram, path, f"{w.dst_block}.{w.dst_port}", sub.inports)
            if port is None:
                raise DiagramError(f"--subsystem {path}: '{w.dst_block}.{w.dst_port}' reads "
                                   f"'{src}' from outside the subsystem, not through one of its "
                                   f"inputs ({sub.ports_text()})", location=w.location)
            src = f"{port}.y"
        b.connect(src, f"{w.dst_block}.{w.dst_port}", location=w.location)
    for port in sub.outports:
        signal = diagram.aliases[f"{path}.{port}"]
        if not signal.startswith(prefix):  # an input passed straight through
            through = _port_of(diagram, path, f"{path}.{port}", sub.inports)
            if through is None:
                raise DiagramError(f"--subsystem {path}: its output '{port}' is '{signal}', "
                                   f"outside the subsystem")
            signal = f"{through}.y"
        b.add(port, Outport(), location=sub.location)
        b.connect(signal, f"{port}.u")
    for signal, bound in diagram.limits.items():
        if signal.startswith(prefix):
            b.limit(signal, bound)
    if sub.outports:
        b.record(*sub.outports)
    return b.build()
