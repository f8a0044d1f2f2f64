"""The sheets of a diagram with subsystems: one per subsystem drawn expanded, from the wires as
written (``Diagram.written_wires``), whose ends name the subsystems' ports.

A written wire's ends are a block (``ctl/p.u``), a subsystem's port seen from outside
(``ctl.e``, ``ctl.u``) or from inside (its Inport's output ``ctl/e.y``, its Outport's input
``ctl/u.u``). A wire is drawn on the sheet of the innermost subsystem holding both its ends;
an end deeper than that sheet's boxes (a wire written straight to a block inside a subsystem,
past its ports, as Python may) is drawn at the subsystem's box, on a port named by the inner
block's path (``i.y``). Names on a sheet are local (``p``); the drawing's ids add the path.
"""
from __future__ import annotations

from ..core.flatten import SEP
from .model import Box, Link, Pin, Sheet, leaf_boxes

SUBSYSTEM = "Subsystem"
INPORT, OUTPORT = "Inport", "Outport"


def _parent(name: str) -> str:
    return name.rpartition(SEP)[0]


def _inside(name: str, path: str) -> bool:
    return path == "" or name.startswith(path + SEP)


def _common(a: str, b: str) -> str:
    pa, pb = a.split(SEP) if a else [], b.split(SEP) if b else []
    out = []
    for x, y in zip(pa, pb):
        if x != y:
            break
        out.append(x)
    return SEP.join(out)


def _width(diagram, block: str, port: str) -> int:
    signal = f"{block}.{port}"
    if signal in diagram.widths:
        return diagram.widths[signal]
    return diagram.widths[diagram.aliases[signal]]


def sheet_of(diagram, path: str, depth: int | None, name: str, title: str = "",
             notes: tuple[str, ...] = ()) -> Sheet:
    """The sheet of subsystem ``path`` ('' for the diagram itself), its subsystems expanded
    ``depth`` more levels (None: all)."""
    prefix = path + SEP if path else ""
    subs = diagram.subsystems
    here = subs.get(path)
    order: list[tuple[str, str]] = []  # ('block' | 'sub', flat name), in declaration order
    for bname in diagram.blocks:
        if not _inside(bname, path):
            continue
        rest = bname[len(prefix):]
        if SEP not in rest:
            order.append(("block", bname))
        elif ("sub", prefix + rest.split(SEP)[0]) not in order:
            order.append(("sub", prefix + rest.split(SEP)[0]))
    order += [("sub", s) for s in subs if _parent(s) == path and ("sub", s) not in order]

    # the written wires of this sheet, each end as (box, pin); extra pins of subsystem boxes
    links, extra_in, extra_out = [], {}, {}
    for w in diagram.written_wires:
        sheet = _common(_parent(w.src_block), _parent(w.dst_block))
        if sheet != path:
            continue
        src = _end(diagram, path, w.src_block, w.src_port, "out", extra_out)
        dst = _end(diagram, path, w.dst_block, w.dst_port, "in", extra_in)
        links.append(Link(src[0], src[1], dst[0], dst[1], _width(diagram, w.src_block, w.src_port)))

    boxes: dict[str, Box] = {}
    if here is not None:
        for p in here.inports:
            boxes[p] = Box(p, INPORT, (), (Pin("y", _width(diagram, path, p)),),
                           direct=frozenset({"y"}))
    for kind, flat in order:
        if kind == "block":
            boxes.update(leaf_boxes(diagram, [flat], prefix))
        else:
            local = flat[len(prefix):]
            inner = None
            if depth is None or depth > 0:
                inner = sheet_of(diagram, flat, None if depth is None else depth - 1, local)
            boxes[local] = _subsystem_box(diagram, flat, local, inner, extra_in.get(local, []),
                                          extra_out.get(local, []))
    if here is not None:
        for p in here.outports:
            boxes[p] = Box(p, OUTPORT, (Pin("u", _width(diagram, path, p)),), ())
    return Sheet(name, boxes, tuple(links), title, notes,
                 here.inports if here is not None else (), here.outports if here is not None else ())


def _end(diagram, path: str, block: str, port: str, side: str, extra: dict) -> tuple[str, str]:
    """A wire end on the sheet of ``path``, as (box, pin); a pin past a subsystem's ports is
    added to ``extra`` (box -> [(pin, width)])."""
    prefix = path + SEP if path else ""
    rest = block[len(prefix):]
    if SEP not in rest:  # a block, a subsystem's port (ctl.e) or this sheet's Inport (e.y)
        return rest, port
    box, _, inner = rest.partition(SEP)
    pin = f"{inner}.{port}"
    pins = extra.setdefault(box, [])
    if pin not in [p for p, _ in pins]:
        pins.append((pin, _width(diagram, block, port)))
    return box, pin


def _subsystem_box(diagram, flat: str, local: str, inner: Sheet | None, extra_in, extra_out) -> Box:
    sub = diagram.subsystems[flat]
    inputs = tuple(Pin(p, _width(diagram, flat, p)) for p in sub.inports)
    inputs += tuple(Pin(p, w) for p, w in extra_in)
    outputs = tuple(Pin(p, _width(diagram, flat, p)) for p in sub.outports)
    outputs += tuple(Pin(p, w) for p, w in extra_out)
    state = sum(diagram.widths[f"{n}.{s}"] for n, blk in diagram.blocks.items()
                if _inside(n, flat) for s in blk.states)
    direct = frozenset(p for p in sub.outports if _reads_input(diagram, flat, diagram.aliases[f"{flat}.{p}"]))
    direct |= frozenset(p for p, _ in extra_out
                        if _reads_input(diagram, flat, f"{flat}{SEP}{p}"))
    return Box(local, SUBSYSTEM, inputs, outputs, state=state, direct=direct, inner=inner,
               source=sub.source or "")


def _reads_input(diagram, path: str, signal: str) -> bool:
    """Whether flat output ``signal`` reads, at the same tick, a signal from outside subsystem
    ``path`` (through blocks with direct feedthrough): the subsystem's output is then direct."""
    seen, stack = set(), [signal]
    while stack:
        block, port = stack.pop().rsplit(".", 1)
        if not _inside(block, path):
            return True
        if (block, port) in seen:
            continue
        seen.add((block, port))
        for inp in diagram.blocks[block].output_ports[port].depends_on:
            stack.append("{}.{}".format(*diagram.driver[(block, inp)]))
    return False
