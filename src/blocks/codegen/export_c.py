"""A compiled diagram as a self-contained C program (libc and libm only): `blocks export-c`.

The program runs exactly the ticks the compiled engine's native tick runner runs
(:mod:`blocks.codegen.runner`), for one configuration: the same C kernels, in the same order,
on the same arena. It is made from what a run of the compiled engine already holds, through
the contract of :class:`~blocks.codegen.runner.NativeKernel`: each kernel names its C
function, whose library knows its sources and the C names of its job structs
(:func:`blocks.codegen.build.library_of_symbol`); its job is a ctypes struct whose pointers
point into the arena (they become offsets into the program's ``signals``), into read-only
numpy arrays (``static const`` data), into writable ones (arrays of the program's state) or
into other ctypes objects (more jobs). Every value is the one the Simulator holds after its
reset and initialisation at t = 0 (an NN's weights drawn from the seed, a plant's state set
from its initial-condition inputs), baked into ``<name>_init``.

The generated ``<name>.c`` declares the job structs again from their ctypes mirrors (the
layout the engine's kernels already read, checked against their C when the engine loads) and
calls the kernels' functions through ``const void *`` job pointers, as the tick runner does;
the kernels' own files are copied next to it, each its own translation unit, unchanged.

A hybrid diagram exports where the compiled engine integrates it in its native loop
(fixed-step rk4, :mod:`blocks.codegen.hybrid`): the integration is one more kernel of the
tick, ``hybrid_rk4``, whose job points to the kernels it calls at every stage (the live
outputs' and the derivatives'); those are found through its ``keep`` like its arrays, and
their function pointers are set by ``<name>_bind``. Such a program also has
``<name>_discrete_update`` and ``<name>_derivatives`` (the tick without the integration,
and the derivatives at (t, x)), for a model-exchange FMU (:mod:`blocks.fmu.diagram_exchange`).
"""
from __future__ import annotations

import ctypes
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.cut import cut_subsystem
from ..core.errors import DiagramError
from ..core.flatten import boundary_ports
from ..core.plan import INTEGRATE
from .build import library_of_symbol
from .c_body import body_text
from .c_header import header_text
from .c_text import dtype_c, identifier, literal, numbers, signal_macro
from .runner import JOB, JOB_TICK, NativeKernel, _natives_of

__all__ = ["CPort", "CProgram", "c_program", "export_c", "C_FLAGS"]

#: the flags the program is written for (a test builds it with them)
C_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")

_SCALARS = {"d": "double", "f": "float", "l": "long", "L": "unsigned long", "i": "int",
            "I": "unsigned int", "h": "short", "H": "unsigned short", "b": "signed char",
            "B": "unsigned char", "q": "long long", "Q": "unsigned long long", "c": "char"}


@dataclass(frozen=True)
class CPort:
    """A signal the program reads or writes: ``name`` (``plant.q``, or an Inport's block
    name), its first column in ``signals``, width, unit ('' when the block gives none) and
    description."""

    name: str
    offset: int
    width: int
    unit: str = ""
    doc: str = ""


@dataclass
class CProgram:
    """The C of one diagram: ``files`` ({file name: text}: ``<name>.h``, ``<name>.c`` and the
    kernels' own sources), ``units`` (the ``.c`` files to compile, ``<name>.c`` first),
    ``name`` (the C prefix), ``T`` (s), ``steps`` (the diagram's run), ``inputs`` and
    ``outputs`` (:class:`CPort`), ``width`` (doubles in ``signals``), ``signals`` (every
    signal and state: name -> (first column, width)), ``start`` (``signals`` at t = 0) and
    ``states`` (a hybrid program's continuous states, :class:`CPort` named ``block.state``,
    in the order ``<name>_derivatives`` packs their derivatives; empty for a discrete one)."""

    name: str
    files: dict[str, str]
    units: tuple[str, ...]
    T: float
    steps: int
    inputs: tuple[CPort, ...]
    outputs: tuple[CPort, ...]
    width: int
    signals: dict[str, tuple[int, int]] = field(default_factory=dict)
    start: np.ndarray | None = None
    states: tuple[CPort, ...] = ()

    def write(self, folder: str | Path) -> list[Path]:
        """Write every file into ``folder`` (made if missing); returns their paths."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        paths = []
        for name, text in self.files.items():
            path = folder / name
            path.write_text(text, encoding="utf-8")
            paths.append(path)
        return paths


@dataclass(eq=False)
class _Region:
    """Memory a job points into: the arena, a numpy array's buffer or a ctypes object."""

    start: int
    size: int
    obj: object
    kind: str  # "arena", "constant", "state", "ctypes"
    name: str = ""
    c_type: str = ""  # element type of numpy regions


def _owner(a: np.ndarray) -> np.ndarray:
    while isinstance(a.base, np.ndarray):
        a = a.base
    return a


def _reachable(obj, found: list, seen: set) -> None:
    """The numpy arrays and ctypes objects reachable from ``obj`` (see NativeKernel)."""
    if id(obj) in seen or obj is None:
        return
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        found.append(_owner(obj))
    elif isinstance(obj, (ctypes.Structure, ctypes.Array, ctypes.Union)):
        found.append(obj)
        for value in getattr(obj, "__dict__", {}).values():
            _reachable(value, found, seen)
        objects = getattr(obj, "_objects", None)
        if isinstance(obj, ctypes.Array) or isinstance(objects, dict):
            for value in (objects.values() if isinstance(objects, dict) else ()):
                _reachable(value, found, seen)
    elif isinstance(obj, (tuple, list, set, frozenset)):
        for value in obj:
            _reachable(value, found, seen)
    elif isinstance(obj, dict):
        for value in obj.values():
            _reachable(value, found, seen)


class _Writer:
    """Names the regions, declares the struct types and writes the statements that fill them."""

    def __init__(self, prefix: str, arena: np.ndarray, struct_names: dict):
        self.prefix = prefix
        self.arena = _Region(arena.ctypes.data, arena.nbytes, arena, "arena", "signals", "double")
        self.regions: list[_Region] = []
        self.struct_names = struct_names  # ctypes class -> C name
        self.typedefs: list[str] = []
        self._declared: set = set()
        self.jobs: list[_Region] = []      # ctypes regions, in the order they were named
        self.data: list[_Region] = []      # numpy regions, in the order they were named
        self.bind: list[str] = []          # statements of <prefix>_bind
        self.tables: list[str] = []        # static const data
        self.functions: dict[int, str] = {}  # address -> C name of the kernels jobs point to
        # the model's members and the program's own file-scope names
        self._names: set[str] = {"signals", "tick", "jobs", "diverged", "signals_start",
                                 "signal_names", "signal_columns", "c"}

    # ---------------------------------------------------------------- types
    def type_name(self, ctype) -> str:
        if isinstance(ctype, type) and issubclass(ctype, ctypes.Structure):
            self.declare(ctype)
            return self.struct_names.get(ctype) or identifier(ctype.__name__.lstrip("_"))
        if ctype is ctypes.c_void_p or ctype is ctypes.c_char_p:
            return "void *"
        if isinstance(ctype, type) and issubclass(ctype, ctypes._Pointer):
            return self.type_name(ctype._type_) + " *"
        code = getattr(ctype, "_type_", None)
        if isinstance(code, str) and code in _SCALARS:
            return _SCALARS[code]
        raise DiagramError(f"export-c: a job field of ctypes type {ctype!r} has no C form")

    def declaration(self, ctype, name: str) -> str:
        dims = []
        while isinstance(ctype, type) and issubclass(ctype, ctypes.Array):
            dims.append(ctype._length_)
            ctype = ctype._type_
        base = self.type_name(ctype)
        return f"{base}{'' if base.endswith('*') else ' '}{name}" + "".join(f"[{d}]" for d in dims)

    def declare(self, struct) -> None:
        if struct in self._declared:
            return
        self._declared.add(struct)
        fields = [f"    {self.declaration(f[1], f[0])};" for f in struct._fields_]
        name = self.struct_names.get(struct) or identifier(struct.__name__.lstrip("_"))
        self.typedefs.append("typedef struct {\n" + "\n".join(fields) + f"\n}} {name};")

    # ---------------------------------------------------------------- regions
    def add_regions(self, objects) -> None:
        known = {(r.start, r.size) for r in self.regions}
        for obj in objects:
            if isinstance(obj, np.ndarray):
                start, size = obj.ctypes.data, obj.nbytes
                kind = "state" if obj.flags.writeable else "constant"
            else:
                start, size, kind = ctypes.addressof(obj), ctypes.sizeof(obj), "ctypes"
            if start == self.arena.start or (start, size) in known or size == 0:
                continue
            known.add((start, size))
            self.regions.append(_Region(start, size, obj, kind))

    def region_at(self, address: int) -> _Region | None:
        a = self.arena
        if a.start <= address < a.start + a.size:
            return a
        inside = [r for r in self.regions if r.start <= address < r.start + r.size]
        inside.sort(key=lambda r: (r.kind != "ctypes", r.size))  # typed objects first
        return inside[0] if inside else None

    def _name(self, region: _Region, hint: str) -> None:
        base = identifier(hint)
        name, n = base, 2
        while name in self._names:
            name, n = f"{base}_{n}", n + 1
        self._names.add(name)
        region.name = name
        if region.kind == "ctypes":
            self.jobs.append(region)
            self.fill(region.obj, type(region.obj), f"m->jobs.{name}", name)
        else:
            obj = region.obj
            if not obj.flags.c_contiguous:
                raise DiagramError(f"export-c: {hint}: a job points into an array that is not "
                                   f"contiguous")
            region.c_type = dtype_c(obj.dtype) or ""
            if not region.c_type:
                raise DiagramError(f"export-c: {hint}: a job points into an array of {obj.dtype}, "
                                   f"which has no C type here")
            self.data.append(region)

    def pointer(self, address: int | None, where: str) -> str:
        """The C expression of a pointer the job field ``where`` holds."""
        if not address:
            return "NULL"
        region = self.region_at(address)
        if region is None:
            raise DiagramError(f"export-c: the job field {where} points outside the arena and "
                               f"every array its kernel keeps (see blocks.codegen.runner."
                               f"NativeKernel)")
        if not region.name:  # named after the field that points to it (a view's .p dropped)
            path = re.sub(r"\.p$", "", where.replace("m->jobs.", ""))
            self._name(region, re.sub(r"[.\[]", "_", path).replace("]", ""))
        offset = address - region.start
        if region.kind == "ctypes":
            obj = region.obj
            if isinstance(obj, ctypes.Array):
                item = ctypes.sizeof(obj._type_)
                if offset % item == 0:
                    return f"&m->jobs.{region.name}[{offset // item}]"
            elif offset == 0:
                return f"&m->jobs.{region.name}"
            return f"(void *)((char *)&m->jobs.{region.name} + {offset})"
        item = region.obj.itemsize if region.kind != "arena" else 8
        base = {"arena": "m->signals", "state": f"m->{region.name}",
                "constant": region.name}[region.kind]
        index = f" + {offset // item}" if offset // item else ""
        if offset % item:
            return f"(void *)((const char *){base} + {offset})"
        return f"(void *)({base}{index})"

    def fill(self, value, ctype, lvalue: str, hint: str) -> None:
        """Statements of <prefix>_bind setting ``lvalue`` (of ctypes type ``ctype``) to
        ``value``."""
        if isinstance(ctype, type) and issubclass(ctype, ctypes.Structure):
            self.declare(ctype)
            for f in ctype._fields_:
                self.fill(getattr(value, f[0]), f[1], f"{lvalue}.{f[0]}", f"{hint}_{f[0]}")
            return
        if isinstance(ctype, type) and issubclass(ctype, ctypes.Array):
            inner = ctype
            while isinstance(inner, type) and issubclass(inner, ctypes.Array):
                inner = inner._type_
            code = getattr(inner, "_type_", None)
            if isinstance(code, str) and code in _SCALARS:  # numbers: a table, copied
                values = np.ctypeslib.as_array(value).ravel()
                c_type = _SCALARS[code]
                if not np.any(values):
                    return  # <prefix>_init clears the struct
                table = self._table_name(hint)
                self.tables.append(f"static const {c_type} {table}[{values.size}] = {{\n    "
                                   f"{numbers(values, c_type)}\n}};")
                self.bind.append(f"memcpy({lvalue}, {table}, sizeof {lvalue});")
                return
            for i in range(ctype._length_):
                self.fill(value[i], ctype._type_, f"{lvalue}[{i}]", f"{hint}_{i}")
            return
        if ctype is ctypes.c_void_p or (isinstance(ctype, type) and issubclass(ctype, ctypes._Pointer)):
            address = value if isinstance(value, int) or value is None else \
                ctypes.cast(value, ctypes.c_void_p).value
            if address in self.functions:  # a kernel a kernel calls (the rk4's live outputs):
                # copied as bytes, since ISO C converts no function pointer to a void *
                self.bind.append(f"{{ void (*fn)(void) = (void (*)(void)){self.functions[address]}; "
                                 f"memcpy(&{lvalue}, &fn, sizeof fn); }}")
                return
            self.bind.append(f"{lvalue} = {self.pointer(address, lvalue)};")
            return
        c_type = self.type_name(ctype)
        if value or math.copysign(1.0, float(value)) < 0:  # init clears the rest (not -0.0)
            self.bind.append(f"{lvalue} = {literal(value, c_type)};")

    def _table_name(self, hint: str) -> str:
        base = identifier(hint)
        name, n = base, 2
        while name in self._names:
            name, n = f"{base}_{n}", n + 1
        self._names.add(name)
        return name


def _job_of(kernel: NativeKernel):
    """The ctypes struct at the kernel's job address, found in what it keeps."""
    found: list = []
    _reachable(kernel.keep, found, set())
    for obj in found:
        if isinstance(obj, ctypes.Structure) and ctypes.addressof(obj) == kernel.job:
            return obj, found
    raise DiagramError(f"export-c: the kernel {kernel.function or hex(kernel.address)} keeps no "
                       f"ctypes struct at its job's address (see blocks.codegen.runner.NativeKernel)")


def _called_by(kernel: NativeKernel) -> list[NativeKernel]:
    """The kernels ``kernel`` calls itself (those its ``keep`` holds: the live outputs' and
    derivatives' of a hybrid plan's ``hybrid_rk4``), depth first, each once."""
    found: list[NativeKernel] = []

    def walk(obj, seen: set) -> None:
        if id(obj) in seen:
            return
        seen.add(id(obj))
        if isinstance(obj, NativeKernel):
            if obj is not kernel and all(obj is not k for k in found):
                walk(obj.keep, seen)
                found.append(obj)
        elif isinstance(obj, (tuple, list)):
            for value in obj:
                walk(value, seen)

    walk(kernel.keep, set())
    return found


def _missing_message(plan, missing) -> str:
    blocks = list(dict.fromkeys(step.block for step in missing))
    named = ", ".join(f"{b} ({plan.blocks[b].type_label()})" if hasattr(plan.blocks[b], "type_label")
                      else b for b in blocks)
    return (f"export-c: no C form for block{'s' if len(blocks) > 1 else ''} {named}: the compiled "
            f"engine has no native kernel for {'them' if len(blocks) > 1 else 'it'}")


def _state_unit(diagram, bname: str, state: str) -> tuple[str, str]:
    spec = diagram.blocks[bname].states.get(state)
    return (getattr(spec, "unit", "") or "", getattr(spec, "doc", "") or "")


def _port_unit(diagram, signal: str) -> tuple[str, str]:
    bname, port = signal.split(".", 1)
    blk = diagram.blocks[bname]
    spec = blk.output_ports.get(port)
    return (spec.unit, spec.doc) if spec is not None else ("", "")


def _hybrid_phases(plan, arena, origin: dict):
    """The phases of a hybrid ``plan`` as the compiled engine's native loop runs them
    (:func:`blocks.codegen.hybrid.hybrid_phases`: its rk4 one kernel of the tick), or a
    one-line DiagramError naming the continuous blocks and why their integration has no C
    (an adaptive solver, events, blocks without C)."""
    from .hybrid import hybrid_phases

    why: list[str] = []
    phases = hybrid_phases(plan, arena, why, origin)
    if phases is None:
        continuous = list(dict.fromkeys(b for b, *_ in plan.integration.states))
        blk = plan.blocks[continuous[0]]
        raise DiagramError(f"export-c: the continuous states of "
                           f"{', '.join(continuous)} have no C form here (the program integrates "
                           f"as the compiled engine's native loop does, or not at all): "
                           f"{'; '.join(why) or 'its plan has steps without C'}",
                           block=continuous[0], location=getattr(blk, "location", None))
    return phases


def _check_unique_macros(prefix: str, names) -> None:
    """A DiagramError naming two signals (or ports) whose C macros would be one and the same
    (``ctl/i.y`` and ``ctl_i.y``: both PREFIX_CTL_I_Y)."""
    owners: dict[str, str] = {}
    for name in names:
        macro = signal_macro(prefix, name)
        other = owners.setdefault(macro, name)
        if other != name:
            raise DiagramError(f"export-c: the signals '{other}' and '{name}' would have the same "
                               f"C name {macro}; rename one of their blocks")


def c_program(diagram, name: str | None = None, *, seed=None,
              subsystem: str | None = None, solver=None) -> CProgram:
    """The C program of ``diagram`` (a built :class:`~blocks.core.diagram.Diagram`), one
    configuration with ``seed`` (default the diagram's). Its inputs are the diagram's Inport
    blocks, its outputs its Outport blocks (or, without any, its recorded signals).
    ``subsystem``: the program of only the subsystem at that path (``ctl``, ``ctl/inner``),
    cut out with the parameter values the diagram gives it (:func:`blocks.core.cut.cut_subsystem`:
    its inputs and outputs are the subsystem's ports; default name: the path, '/' as '_').
    DiagramError (one line) for a diagram with a block the compiled engine has no native
    kernel for (naming every such block), for continuous states the compiled engine's rk4
    does not integrate (an adaptive solver, events, blocks without C: naming the continuous
    blocks and why), for a ``subsystem`` the diagram does not have (naming those it has), or
    when the compiled engine's C cannot be built here. ``solver``: instead of the diagram's
    (a model-exchange FMU's importer integrates, so its program is made with rk4 whatever the
    diagram says)."""
    from ..core.simulator import Simulator
    from .build import BuildError

    if subsystem is not None:
        diagram = cut_subsystem(diagram, subsystem)
    prefix = identifier(name or diagram.name or "diagram")
    # a hybrid diagram's run on "auto" has the compiled implementations too; whether its
    # integration has C is asked below, so that the error is the export's own
    hybrid = any(blk.continuous_states for blk in diagram.blocks.values())
    try:
        sim = Simulator(diagram, batch=1, seed=seed, engine="auto" if hybrid else "compiled",
                        solver=solver)
        plan = sim.plan
        missing: list = []
        origin: dict = {}
        phases = (_hybrid_phases(plan, sim.arena, origin) if plan.continuous else
                  _natives_of(plan, missing, origin))
    except BuildError as exc:
        raise DiagramError(f"export-c: the compiled engine's C cannot be built here: {exc}") from None
    if phases is None:
        raise DiagramError(_missing_message(plan, missing))
    libraries, struct_names = [], {}
    kernels = [k for outs, upds in phases for k in (*outs, *upds)]
    inner = [k for kernel in kernels for k in _called_by(kernel)]
    for kernel in (*inner, *kernels):
        lib = library_of_symbol(kernel.function, kernel.address)
        if lib is None:
            step = origin[id(kernel)]
            raise DiagramError(f"export-c: the C kernel of block {step.block} "
                               f"({kernel.function or 'unnamed'}) is not in a library loaded by "
                               f"blocks.codegen.build.host_library, so its source is unknown")
        if lib not in libraries:
            libraries.append(lib)
            struct_names.update(lib.struct_names)
    writer = _Writer(prefix, sim.arena, struct_names)
    calls: dict[int, str] = {}
    prototypes: dict[str, str] = {}
    for kernel in (*inner, *kernels):  # every job and array first: jobs point to each other
        writer.add_regions(_job_of(kernel)[1])
    writer.functions.update((k.address, k.function) for k in inner)
    for kernel in (*inner, *kernels):
        if id(kernel) in calls:
            continue
        step = origin[id(kernel)]
        region = writer.region_at(kernel.job)
        if not region.name:  # named after its block (the integration's after its function)
            writer._name(region, kernel.function if step.block == INTEGRATE else
                         f"{step.block}_derivatives" if step.part == "derivatives" else step.block)
        job_ptr = writer.pointer(kernel.job, step.block)
        args = "const void *job" + ("" if kernel.kind == JOB else
                                    ", long tick" if kernel.kind == JOB_TICK else ", long extra")
        prototypes[kernel.function] = f"void {kernel.function}({args});"
        if any(kernel is k for k in inner) and not any(kernel is k for k in kernels):
            calls[id(kernel)] = ""  # called by the kernel that holds it, not by a phase
            continue
        extra = "" if kernel.kind == JOB else (", m->tick" if kernel.kind == JOB_TICK
                                               else f", {kernel.extra}")
        calls[id(kernel)] = f"{kernel.function}({job_ptr}{extra});  /* {step.block} {step.part} */"
    rk4 = next((k for k in kernels if k.function == "hybrid_rk4"), None)
    if rk4 is not None:  # for <prefix>_derivatives (model exchange)
        prototypes["hybrid_derivatives"] = ("void hybrid_derivatives(const void *job, double t, "
                                            "long tick, double *out);")
    return _assemble(prefix, diagram, sim, plan, phases, writer, calls, prototypes, libraries, rk4)


def _signal_table(diagram, sim) -> dict[str, tuple[int, int]]:
    """Every output and state of the arena: name -> (first column, width), by column."""
    table = {}
    for bname, blk in diagram.blocks.items():
        for port in (*blk.output_ports, *blk.states):
            a, b = sim.offsets[f"{bname}.{port}"]
            table[f"{bname}.{port}"] = (a, b - a)
    return dict(sorted(table.items(), key=lambda item: item[1][0]))


def _outputs(diagram, signals) -> tuple[CPort, ...]:
    """The program's outputs: the diagram's own Outport blocks, named after them, with the unit
    of what drives them; without Outports, its recorded signals."""
    outports = boundary_ports(diagram.blocks)[1]
    if outports:
        return tuple(CPort(p, *signals[f"{p}.y"],
                           *_port_unit(diagram, "{}.{}".format(*diagram.driver[(p, "u")])))
                     for p in outports)
    return tuple(CPort(s, *signals[diagram.source_of(s)], *_port_unit(diagram, diagram.source_of(s)))
                 for s in diagram.recorded)


def _assemble(prefix, diagram, sim, plan, phases, writer, calls, prototypes, libraries,
              rk4=None) -> CProgram:
    signals = _signal_table(diagram, sim)
    start = sim.arena[0].copy()
    inputs = tuple(CPort(b, *signals[f"{b}.{next(iter(blk.output_ports))}"],
                         *_port_unit(diagram, f"{b}.{next(iter(blk.output_ports))}"))
                   for b, blk in diagram.blocks.items() if getattr(blk, "external_input", False))
    outputs = _outputs(diagram, signals)
    _check_unique_macros(prefix, [*signals, *(p.name for p in (*inputs, *outputs))])
    width = sim.arena.shape[1]
    states = () if rk4 is None else tuple(
        CPort(f"{b}.{st}", a, stop - a, *_state_unit(diagram, b, st))
        for b, st, a, stop in plan.integration.states)
    integration = None if rk4 is None else (rk4, writer.pointer(rk4.job, "hybrid_rk4"))
    header = header_text(prefix, diagram, plan, signals, inputs, outputs, width, writer, libraries,
                         states)
    body = body_text(prefix, plan, phases, writer, calls, prototypes, signals, start, width,
                     integration)
    files = {f"{prefix}.h": header, f"{prefix}.c": body}
    units = [f"{prefix}.c"]
    for lib in libraries:
        for fname, text in lib.sources.items():
            if fname in files and files[fname] != text:
                raise DiagramError(f"export-c: two libraries have a file {fname} that differ")
            files[fname] = text
        units += [f for f in lib.compile_files if f not in units]
    steps = int(round(diagram.duration / diagram.T)) if getattr(diagram, "duration", None) else 0
    return CProgram(prefix, files, tuple(units), float(plan.T), steps, inputs, outputs, width,
                    signals, start, states)


def export_c(diagram, folder: str | Path, name: str | None = None, *, seed=None,
             subsystem: str | None = None) -> CProgram:
    """Write the C program of ``diagram`` (or of its ``subsystem``; see :func:`c_program`)
    into ``folder``."""
    program = c_program(diagram, name, seed=seed, subsystem=subsystem)
    program.write(folder)
    return program
