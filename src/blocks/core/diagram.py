"""The checked signal-flow graph a :class:`~blocks.core.builder.DiagramBuilder` builds.

:class:`Diagram` checks the blocks and wires it is given (ports, widths, drivers, algebraic
loops), resolves signal names and fixes the execution order; the result is immutable. Every
problem is a :class:`DiagramError` naming block and port and, for diagrams read from YAML,
file/line/column. ``DiagramBuilder`` and ``build`` are defined in :mod:`blocks.core.builder`
(which imports this module) and are still importable from here.
"""
from __future__ import annotations

import hashlib
import math
import re
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Iterable

from .block import Block, stream_key
from .errors import DiagramError, SourceLocation
from .flatten import SEP, Flattening, hierarchy_lines

if TYPE_CHECKING:
    from .builder import DiagramBuilder

MAX_RATE_PERIOD = 4096  # ticks: one call list per phase of the multirate pattern
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
#: a block's name: identifiers joined by '/', the path of the subsystems it is in (Simulink's)
_PATH = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$")


@dataclass(frozen=True)
class Wire:
    src_block: str
    src_port: str
    dst_block: str
    dst_port: str
    location: SourceLocation | None = None

    def __str__(self) -> str:
        return f"{self.src_block}.{self.src_port} -> {self.dst_block}.{self.dst_port}"


@dataclass(frozen=True)
class Unit:
    """One scheduled output computation: a block's shared ``outputs`` or one port's ``compute``."""

    block: str
    ports: tuple[str, ...]
    own_compute: bool

    def __str__(self) -> str:
        return f"{self.block}.{self.ports[0]}" if self.own_compute else \
            f"{self.block}[{', '.join(self.ports)}]"


def split_signal(text: str, location: SourceLocation | None = None, what: str = "signal") -> tuple[str, str | None]:
    """'block.port' -> (block, port); 'block' -> (block, None). A block inside subsystems is
    named by its path, 'ctl/nn.y'."""
    if not isinstance(text, str):
        raise DiagramError(f"expected a {what} 'block.port', got {text!r}", location=location)
    parts = text.strip().split(".")
    if len(parts) > 2 or not _PATH.match(parts[0]) or not all(_NAME.match(p) for p in parts[1:]):
        raise DiagramError(f"malformed {what} {text!r}; expected 'block.port'", location=location)
    return parts[0], (parts[1] if len(parts) == 2 else None)


class Diagram:
    """A checked, read-only signal-flow graph with its execution order and run settings.

    Attributes (all read-only; mappings are read-only views): ``T`` (base sample time, s),
    ``name``, ``blocks`` (name -> Block), ``wires``, ``driver`` (input (block, port) -> output
    (block, port)), ``widths`` ('block.port' -> width of every output, input and state),
    ``order`` (tuple of :class:`Unit`), ``recorded`` (signal names as the user wrote them: a
    recorded input is 'block.input', holding its driver's values, see :meth:`source_of`),
    ``limits`` (output or state -> bound), ``rate_period`` (ticks).

    Subsystems (:mod:`blocks.core.flatten`): ``subsystems`` (path -> Subsystem, every level)
    and ``aliases`` (a subsystem port, 'ctl.y', -> the flat signal in its place); blocks inside
    subsystems are named by their paths, 'ctl/nn'. ``written_wires``: the wires as written,
    with the subsystems' ports kept ('err.y -> ctl.e', 'ctl/e.y -> ctl/p.u'), for drawings.
    ``crossings``: an input ('ctl/p.u') or a subsystem output ('ctl.y') whose value came
    through subsystem ports -> those ports ('ctl.e', innermost first), so that a subsystem can
    be cut out again (:mod:`blocks.core.cut`).

    Run settings, the defaults of :class:`~blocks.core.simulator.Simulator`: ``duration``
    (s, or None), ``seed`` (int or one per batch row), ``batch``, ``solver`` (the
    :class:`~blocks.core.solver.Solver` of its continuous states). Provenance: ``source``
    (file), ``files`` and ``texts`` (file -> text, parents of ``extends`` first),
    ``overrides`` (the ``key=value`` texts applied), ``spec`` (the parsed file, or None).
    """

    def __init__(self, builder: DiagramBuilder):
        builder._check_open("build again")
        self.T = builder.T
        self.name = builder.name
        self.source = builder.source
        self.duration = builder.duration
        self.solver = builder.solver
        self.seed = tuple(builder.seed) if isinstance(builder.seed, list) else builder.seed
        self.batch = builder.batch
        self.texts = MappingProxyType(dict(builder.texts))
        self.files = tuple(builder.texts)
        self.overrides = builder.overrides
        self.spec = builder.spec
        self.subsystems = MappingProxyType(dict(builder.subsystems))
        flat = Flattening(builder._ports, builder.blocks)
        self.blocks = {n: b for n, b in builder.blocks.items() if n not in flat.port_blocks}
        self.wires: tuple[Wire, ...] = tuple(Wire(*w) for w in flat.wires(
            (w.src_block, w.src_port, w.dst_block, w.dst_port, w.location) for w in builder.wires))
        # an included Diagram's own ports may be driven from this one's: follow them here too
        included = {alias: "{}.{}".format(*flat.resolve(*signal.rsplit(".", 1)))
                    for alias, signal in builder.aliases.items()}
        self.aliases = MappingProxyType({**included, **self._port_aliases(flat)})
        self.written_wires: tuple[Wire, ...] = tuple(builder.written_wires)
        crossings = dict(builder.crossings)  # an included Diagram's, then this one's after them
        for where, ports in flat.crossings.items():
            crossings[where] = crossings.get(where, ()) + ports
        self.crossings = MappingProxyType(crossings)
        if not self.blocks:
            raise DiagramError("the diagram has no blocks")
        self._check_stream_keys()
        self.driver: dict[tuple[str, str], tuple[str, str]] = {}
        self._check_wires()
        self.widths: dict[str, int] = {}
        self._resolve_widths()
        for check in flat.width_checks():
            if self.widths[check.signal] != check.width:
                raise DiagramError(f"width mismatch: '{check.signal}' has width "
                                   f"{self.widths[check.signal]} but the subsystem port "
                                   f"'{check.port}' has width {check.width}",
                                   port=check.port, location=check.location)
        self.order = tuple(self._schedule())
        self.rate_period = self._rate_period()
        self.recorded: tuple[str, ...] = self._resolve_recorded(builder.recorded)
        self.limits = {}
        for sig, (bound, loc) in builder.limits.items():
            for resolved in self._resolve_signal(sig, loc):  # 'block' alone: all its outputs
                self.limits[resolved] = bound
        for name in ("blocks", "driver", "widths", "limits"):
            object.__setattr__(self, name, MappingProxyType(getattr(self, name)))
        self._wire_of = MappingProxyType(self._wire_of)
        for blk in self.blocks.values():
            blk._owner = f"diagram '{self.name}'"
        builder._built = self.name
        self._frozen = True

    def __setattr__(self, name: str, value) -> None:
        if getattr(self, "_frozen", False):
            raise AttributeError(f"a built Diagram is read-only (cannot set '{name}'); build a "
                                 f"new one, e.g. with overrides")
        object.__setattr__(self, name, value)

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"a built Diagram is read-only (cannot delete '{name}')")

    @staticmethod
    def _port_aliases(flat: Flattening) -> dict[str, str]:
        """Every subsystem port, by both of its names ('ctl.y' and 'ctl/y.u', 'ctl.u' and
        'ctl/u.y') -> the flat signal in its place."""
        out = {}
        for path, sub in flat.subsystems.items():
            for p in sub.inports:
                signal = "{}.{}".format(*flat.resolve_input(path, p))
                out[f"{path}.{p}"] = out[f"{path}{SEP}{p}.y"] = signal
            for p in sub.outports:
                signal = "{}.{}".format(*flat.resolve(path, p))
                out[f"{path}.{p}"] = out[f"{path}{SEP}{p}.u"] = signal
        return out

    # read-only views do not pickle: ship plain dicts (to worker processes) and wrap them again
    _VIEWS = ("blocks", "driver", "widths", "limits", "texts", "_wire_of", "subsystems", "aliases",
              "crossings")

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        for name in self._VIEWS:
            state[name] = dict(state[name])
        return state

    def __setstate__(self, state: dict) -> None:
        for name in self._VIEWS:
            state[name] = MappingProxyType(state[name])
        self.__dict__.update(state)

    def metadata(self) -> dict[str, Any]:
        """What the Results of a run remember of this diagram: its files, their texts and the
        overrides applied (the same from Python and from the CLI)."""
        return {"diagram_files": list(self.files), "diagram_texts": dict(self.texts),
                "overrides": list(self.overrides)}

    def file_digests(self) -> dict[str, list[str]]:
        """The files the blocks read (:meth:`Block.depends_on_files`): 'block.param' ->
        [absolute path, sha256 of the file's bytes now]."""
        out = {}
        for bname, blk in self.blocks.items():
            for param, path in blk.depends_on_files().items():
                out[f"{bname}.{param}"] = [str(path), hashlib.sha256(Path(path).read_bytes()).hexdigest()]
        return out

    def key_material(self, overrides: Iterable[str] | None = None) -> dict[str, Any]:
        """What a cache key of a run of this diagram holds of the diagram: the texts of its
        files, the ``overrides`` (default: those it was built with) and the files its blocks
        read (:meth:`file_digests`). An override of a parameter that names a file counts by
        that file, not by its text: a relative and an absolute path to one FMU are one key, and
        a relative one resolved in another folder is another."""
        files = self.file_digests()
        given = self.overrides if overrides is None else overrides
        overrides = [o for o in given if o.partition("=")[0].strip() not in files]
        return {"texts": dict(self.texts), "overrides": overrides, "files": files}

    # ------------------------------------------------------------------ checks
    def _check_stream_keys(self) -> None:
        """Two blocks whose names have one stream key would draw the same random numbers."""
        first: dict[int, str] = {}
        for bname, blk in self.blocks.items():
            other = first.setdefault(stream_key(bname), bname)
            if other != bname:
                where = self.blocks[other].location
                raise DiagramError(
                    f"this block and '{other}'{f' (at {where})' if where else ''} would draw the "
                    f"same random numbers: a block's generators are seeded by its name's stream "
                    f"key (CRC-32, {stream_key(bname):#010x} for both); rename one of them",
                    block=bname, location=blk.location)

    def _port_error(self, message: str, block: str, port: str | None, location) -> DiagramError:
        return DiagramError(message, block=block, port=port, location=location)

    def _check_wires(self) -> None:
        wire_of: dict[tuple[str, str], Wire] = {}
        for w in self.wires:
            for bname, pname, side in ((w.src_block, w.src_port, "output"),
                                       (w.dst_block, w.dst_port, "input")):
                if bname not in self.blocks:
                    known = ", ".join(sorted(self.blocks))
                    raise DiagramError(f"wire '{w}' names an unknown block; blocks are: {known}",
                                       block=bname, location=w.location)
                ports = self.blocks[bname].output_ports if side == "output" else self.blocks[bname].inputs
                if pname not in ports:
                    known = ", ".join(ports) or "none"
                    blk = self.blocks[bname]
                    hint = blk.missing_port_hint(pname, side)
                    raise self._port_error(f"{hint} (wire '{w}')" if hint else
                                           f"unknown {side} port of {blk.type_label()} in wire '{w}'; "
                                           f"its {side}s are: {known}", bname, pname, w.location)
            key = (w.dst_block, w.dst_port)
            if key in wire_of:
                first = wire_of[key]
                raise self._port_error(f"input has two drivers: '{first.src_block}.{first.src_port}'"
                                       f" (at {first.location}) and '{w.src_block}.{w.src_port}'",
                                       w.dst_block, w.dst_port, w.location)
            wire_of[key] = w
            self.driver[key] = (w.src_block, w.src_port)
        self._wire_of = wire_of
        for bname, blk in self.blocks.items():
            for pname, port in list(blk.inputs.items()):
                if (bname, pname) not in self.driver and port.optional:
                    blk.drop_input(pname)
                elif (bname, pname) not in self.driver:
                    raise self._port_error(f"input of {blk.type_label()} has no driver "
                                           f"(wire something to '{bname}.{pname}')",
                                           bname, pname, blk.location)

    def _resolve_widths(self) -> None:
        """Propagate widths along wires and through 'like' declarations until nothing changes."""
        widths: dict[str, int | None] = {}
        for bname, blk in self.blocks.items():
            for p in blk.inputs.values():
                widths[f"{bname}.{p.name}"] = p.width
            for p in blk.output_ports.values():
                widths[f"{bname}.{p.name}"] = p.width
            for s in blk.states.values():
                widths[f"{bname}.{s.name}"] = s.width
        changed = True
        while changed:
            changed = False
            for (db, dp), (sb, sp) in self.driver.items():
                src_w, dst_w = widths[f"{sb}.{sp}"], widths[f"{db}.{dp}"]
                if src_w is not None and dst_w is None:
                    widths[f"{db}.{dp}"] = src_w
                    changed = True
                elif src_w is None and dst_w is not None and self._inherits(sb, sp):
                    widths[f"{sb}.{sp}"] = dst_w
                    changed = True
            for bname, blk in self.blocks.items():
                for item in self._alike(blk):
                    key = f"{bname}.{item.name}"
                    like = f"{bname}.{item.like}" if item.like else None
                    if like is None:
                        continue
                    if widths[key] is None and widths[like] is not None:
                        widths[key] = widths[like]
                        changed = True
                    elif widths[key] is not None and widths[like] is None and item.like in blk.inputs:
                        widths[like] = widths[key]
                        changed = True
        for (db, dp), (sb, sp) in self.driver.items():
            src_w, dst_w = widths[f"{sb}.{sp}"], widths[f"{db}.{dp}"]
            if src_w is not None and dst_w is not None and src_w != dst_w:
                param = self.blocks[db].inputs[dp].width_param
                raise DiagramError(f"width mismatch: '{sb}.{sp}' has width {src_w} but "
                                   f"'{db}.{dp}' expects {dst_w}"
                                   + (f", the width its parameter {param} gives" if param else ""),
                                   block=db, port=dp, param=param,
                                   location=self._wire_of[(db, dp)].location)
        for bname, blk in self.blocks.items():
            # a port or state declared 'like' an input has that input's width; propagation
            # may have fixed both ends from different wires
            for item in self._alike(blk):
                if item.width is not None or item.like is None:
                    continue
                key, like = f"{bname}.{item.name}", f"{bname}.{item.like}"
                if None not in (widths[key], widths[like]) and widths[key] != widths[like]:
                    if item.name in blk.inputs:
                        wire = self._wire_of.get((bname, item.name))
                        text = (f"width mismatch: '{key}' must have the width of '{like}' "
                                f"({widths[like]}) but is driven with width {widths[key]}")
                    else:
                        wire = next((w for w in self.wires if (w.src_block, w.src_port) == (bname, item.name)), None)
                        text = (f"width mismatch: '{key}' has the width of '{like}' "
                                f"({widths[like]}) but is wired where width "
                                f"{widths[key]} is expected")
                    raise self._port_error(text, bname, item.name, wire.location if wire else blk.location)
        for key, w in widths.items():
            if w is None:
                bname, pname = key.split(".")
                raise self._port_error("width cannot be inferred (nothing fixes it); give the block "
                                       "a width parameter", bname, pname, self.blocks[bname].location)
        self.widths = widths  # type: ignore[assignment]

    def _rate_period(self) -> int:
        """Ticks after which the pattern of multirate hits repeats (lcm of every 'every')."""
        period = 1
        for blk in self.blocks.values():
            period = period * blk.every // math.gcd(period, blk.every)
            if period > MAX_RATE_PERIOD:
                slowest = max(self.blocks, key=lambda b: self.blocks[b].every)
                raise DiagramError(f"the blocks' rates repeat only every {period} or more ticks; "
                                   f"use rates with a common multiple of at most {MAX_RATE_PERIOD}",
                                   block=slowest, param="every",
                                   location=self.blocks[slowest].param_locations.get("every"))
        return period

    @staticmethod
    def _alike(blk: Block) -> list:
        """Ports and states whose width may follow another input's ('like')."""
        return list(blk.inputs.values()) + list(blk.output_ports.values()) + list(blk.states.values())

    def _inherits(self, block: str, port: str) -> bool:
        return self.blocks[block].output_ports[port].like is not None

    def units(self) -> list[Unit]:
        """The output computations, one per block (shared outputs) plus one per own-compute port."""
        out = []
        for bname, blk in self.blocks.items():
            shared = tuple(p.name for p in blk.output_ports.values() if p.compute is None)
            if shared:
                out.append(Unit(bname, shared, False))
            out.extend(Unit(bname, (p.name,), True) for p in blk.output_ports.values()
                       if p.compute is not None)
        return out

    def _schedule(self) -> list[Unit]:
        units = self.units()
        unit_of_port = {(u.block, p): i for i, u in enumerate(units) for p in u.ports}
        deps: list[list[int]] = []
        for u in units:
            blk = self.blocks[u.block]
            needed = []
            for p in u.ports:
                for inp in blk.output_ports[p].depends_on:
                    needed.append(unit_of_port[self.driver[(u.block, inp)]])
            deps.append(sorted(set(needed)))
        # Kahn's algorithm, stable in declaration order so the schedule is reproducible.
        indeg = [len(d) for d in deps]
        users: list[list[int]] = [[] for _ in units]
        for i, d in enumerate(deps):
            for j in d:
                users[j].append(i)
        ready = [i for i, n in enumerate(indeg) if n == 0]
        order: list[int] = []
        while ready:
            i = ready.pop(0)
            order.append(i)
            for j in users[i]:
                indeg[j] -= 1
                if indeg[j] == 0:
                    ready.append(j)
        if len(order) < len(units):
            raise self._loop_error(units, unit_of_port, set(range(len(units))) - set(order))
        return [units[i] for i in order]

    def _loop_error(self, units, unit_of_port, stuck: set[int]) -> DiagramError:
        """Find one cycle among the unschedulable outputs and describe it port by port."""
        def successors(node):
            # output port -> (input it drives, output of that block which reads the input)
            for (db, dp), src in self.driver.items():
                if src != node:
                    continue
                for q in self.blocks[db].output_ports:
                    ui = unit_of_port[(db, q)]
                    reads = {i for p in units[ui].ports for i in self.blocks[db].output_ports[p].depends_on}
                    if ui in stuck and dp in reads:
                        yield dp, (db, q)

        nodes = [(units[i].block, p) for i in sorted(stuck) for p in units[i].ports]
        state: dict = {}
        for root in nodes:
            if root in state:
                continue
            stack = [(root, None, successors(root))]
            state[root] = "open"
            while stack:
                node, _, it = stack[-1]
                nxt = next(it, None)
                if nxt is None:
                    state[node] = "done"
                    stack.pop()
                    continue
                via, child = nxt
                if state.get(child) == "open":
                    idx = next(i for i, (n, _, _) in enumerate(stack) if n == child)
                    cycle = [(n, v) for n, v, _ in stack[idx:]] + [(child, via)]
                    return self._describe_loop(cycle)
                if child not in state:
                    state[child] = "open"
                    stack.append((child, via, successors(child)))
        raise AssertionError("unschedulable outputs without a cycle")  # pragma: no cover

    def _describe_loop(self, cycle) -> DiagramError:
        chain = [f"{cycle[0][0][0]}.{cycle[0][0][1]}"]
        shared = []
        for (blk, port), via in cycle[1:]:
            chain += [f"{blk}.{via}", f"{blk}.{port}"]
            if via not in self.blocks[blk].output_ports[port].depends_on:
                # the hop exists only because the port shares the block's outputs() with one
                # that reads the input: say so, or the chain looks wrong
                shared.append(f"{blk}.{port} does not read {blk}.{via} but is computed in one "
                              f"outputs() call with outputs that do")
        b0, p0 = cycle[0][0]
        note = ("; note: " + "; ".join(shared) + " (give such ports their own compute= to "
                "schedule them separately)") if shared else ""
        return DiagramError("algebraic loop (each output in it reads, at the same tick, an input "
                            "that depends on itself; break it with a state such as UnitDelay): "
                            + " -> ".join(chain) + note, block=b0, port=p0,
                            location=self.blocks[b0].location)

    def source_of(self, signal: str) -> str:
        """The output or state that holds ``signal``: an input ('block.port') is its driver's
        output, anything else itself."""
        bname, _, pname = signal.partition(".")
        driver = self.driver.get((bname, pname))
        return f"{driver[0]}.{driver[1]}" if driver is not None else signal

    def _resolve_signal(self, text: str, location, *, inputs_by_driver: bool = True) -> list[str]:
        """The signals 'block.port' or 'block' (all its outputs) names; an input is named by
        its driver's output where ``inputs_by_driver``, else by itself (a recorded input
        keeps the name the user wrote)."""
        bname, pname = split_signal(text, location)
        if text.strip() in self.aliases:  # a subsystem's port: the flat signal in its place
            return [self.aliases[text.strip()]]
        if pname is None and bname in self.subsystems:  # a subsystem alone: all its outputs
            return list(dict.fromkeys(self.aliases[f"{bname}.{p}"]
                                      for p in self.subsystems[bname].outports))
        if pname is not None and bname in self.subsystems:
            sub = self.subsystems[bname]
            raise DiagramError(f"subsystem '{bname}' has no port '{pname}' ({sub.ports_text()})",
                               block=bname, port=pname, location=location)
        if bname not in self.blocks:
            raise DiagramError(f"unknown block in signal '{text}'", block=bname, location=location)
        blk = self.blocks[bname]
        if pname is None:
            return [f"{bname}.{p}" for p in blk.output_ports]
        if pname not in blk.output_ports and pname not in blk.states and pname not in blk.inputs:
            known = ", ".join(list(blk.output_ports) + list(blk.states))
            raise DiagramError(blk.missing_port_hint(pname, "output") or
                               f"no output or state of this name; known: {known}",
                               block=bname, port=pname, location=location)
        if pname in blk.inputs and inputs_by_driver:
            return [self.source_of(f"{bname}.{pname}")]
        return [f"{bname}.{pname}"]

    def _resolve_recorded(self, recorded) -> tuple[str, ...]:
        if not recorded:
            return tuple(f"{b}.{p}" for b, blk in self.blocks.items() for p in blk.output_ports)
        out: list[str] = []
        for text, loc in recorded:
            for sig in self._resolve_signal(text, loc, inputs_by_driver=False):
                if sig not in out:
                    out.append(sig)
        return tuple(out)

    # ------------------------------------------------------------------ reflection
    def _repr_svg_(self) -> str:
        """Jupyter shows a diagram as its drawing (:mod:`blocks.draw`, as ``blocks draw``)."""
        from ..draw import drawing

        return drawing(self).svg()

    def describe_schedule(self) -> str:
        """Text for `blocks check`: the execution order, widths and the state updates."""
        lines = [f"diagram '{self.name}': {len(self.blocks)} blocks, {len(self.wires)} wires, "
                 f"T = {self.T:g} s"]
        lines.append("outputs, in execution order:")
        for i, u in enumerate(self.order, 1):
            blk = self.blocks[u.block]
            reads = sorted({i for p in u.ports for i in blk.output_ports[p].depends_on})
            ports = ", ".join(f"{p}[{self.widths[f'{u.block}.{p}']}]" for p in u.ports)
            rate = f"  every {blk.every}" if blk.every > 1 else ""
            feed = f"  <- reads {', '.join(reads)}" if reads else ""
            lines.append(f"  {i:3d}. {u.block} ({blk.type_label()}): {ports}{feed}{rate}")
        stateful = [b for b, blk in self.blocks.items() if blk.states]
        lines.append("states advanced after every tick: " + (", ".join(
            f"{b}[{sum(self.widths[f'{b}.{s}'] for s in self.blocks[b].states)}]" for b in stateful)
            or "none"))
        lines.append("recorded: " + ", ".join(self.recorded))
        if self.subsystems:
            lines.append("subsystems:")
            lines.extend(hierarchy_lines(self.subsystems, self.blocks))
        return "\n".join(lines)


def __getattr__(name: str):
    # DiagramBuilder and build moved to blocks.core.builder, which imports this module; they are
    # looked up there when first asked for here, so `from blocks.core.diagram import
    # DiagramBuilder` keeps working without a circular import
    if name in ("DiagramBuilder", "build"):
        from . import builder

        return getattr(builder, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["DiagramBuilder", "Diagram", "Wire", "Unit", "build", "split_signal"]
