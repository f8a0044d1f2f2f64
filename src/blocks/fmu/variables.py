"""An FMU's variables, their value slots and references, and the C table (config.h) the
wrapper reads them from.

One :class:`Variable` is one port or parameter of the model, scalar or an array. FMI 2 sees
each element as its own scalar variable named ``name[i]`` (structured naming, 1-based); FMI 3
sees one array variable. Float64 values live in one array ``f[]`` of the instance, Int32 values
in ``n[]``, each variable in consecutive slots.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

CAUSALITIES = ("parameter", "input", "output")
TYPES = ("Float64", "Int32")

# Base-unit exponents of every unit a variable may carry (FMI <UnitDefinitions>).
UNITS: dict[str, dict[str, int]] = {
    "1": {},
    "s": {"s": 1},
    "kg": {"kg": 1},
    "m": {"m": 1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
}


@dataclass(frozen=True)
class Variable:
    """One model variable.

    ``unit`` is required for Float64 (a key of :data:`UNITS`); Int32 carries none (FMI has no
    unit on integers). ``start`` is required for parameters and inputs, one value per element;
    an output given one is a state the importer may set before initialisation ends
    (initial="exact", as the Reference FMUs' BouncingBall h), its model starts from it.
    ``minimum``/``maximum`` bound what a set may write (outside: the set is rejected).
    ``depends_on`` (outputs only) names the inputs the output reads within a step; ``()``
    means it depends on the state only.
    """

    name: str
    causality: str
    type: str = "Float64"
    size: int = 1
    unit: str | None = None
    start: tuple = ()
    minimum: float | None = None
    maximum: float | None = None
    description: str = ""
    depends_on: tuple[str, ...] = ()

    def __post_init__(self):
        if self.causality not in CAUSALITIES:
            raise ValueError(f"{self.name}: causality must be one of {CAUSALITIES}")
        if self.type not in TYPES:
            raise ValueError(f"{self.name}: type must be one of {TYPES}")
        if self.type == "Float64" and self.unit not in UNITS:
            raise ValueError(f"{self.name}: unit {self.unit!r} is not one of {sorted(UNITS)}")
        if self.causality != "output" or self.start:
            if len(self.start) != self.size:
                raise ValueError(f"{self.name}: needs {self.size} start values, got {len(self.start)}")
            if not all(math.isfinite(v) for v in self.start):
                raise ValueError(f"{self.name}: start values must be finite")
        if self.start and self.depends_on:
            raise ValueError(f"{self.name}: an output with a start value is a state; it cannot "
                             "depend on an input")

    @property
    def initial(self) -> str | None:
        """FMI ``initial``: exact for parameters and outputs with a start, calculated for the
        other outputs, none for inputs."""
        if self.causality == "output":
            return "exact" if self.start else "calculated"
        return "exact" if self.causality == "parameter" else None

    def element_names(self) -> list[str]:
        """FMI 2 scalar names: ``tau[1]``.. for an array, the plain name for a scalar."""
        if self.size == 1:
            return [self.name]
        return [f"{self.name}[{i}]" for i in range(1, self.size + 1)]


@dataclass(frozen=True)
class Layout:
    """Slots and value references of every variable, for one FMI version.

    FMI 2: every element is a scalar variable; Float64 element in slot s has value reference
    s + 1, Int32 element in slot s has n_float + 1 + s. FMI 3: variable i (0-based, in
    declaration order) has value reference i + 1; 0 is ``time``.
    """

    variables: tuple[Variable, ...]
    fmi_version: int
    slots: dict[str, int] = field(init=False)
    n_float: int = field(init=False)
    n_int: int = field(init=False)

    def __post_init__(self):
        slots, counts = {}, {"Float64": 0, "Int32": 0}
        names, macros = set(), {}
        for v in self.variables:
            if v.name in names:
                raise ValueError(f"variable {v.name!r} is declared twice")
            if macros.setdefault(slot_macro(v.name), v.name) != v.name:
                raise ValueError(f"variables {macros[slot_macro(v.name)]!r} and {v.name!r} have "
                                 f"the same C name {slot_macro(v.name)}")
            names.add(v.name)
            slots[v.name] = counts[v.type]
            counts[v.type] += v.size
        object.__setattr__(self, "slots", slots)
        object.__setattr__(self, "n_float", counts["Float64"])
        object.__setattr__(self, "n_int", counts["Int32"])

    def value_references(self, v: Variable) -> list[int]:
        """Value reference(s) of ``v``: one per element (FMI 2) or one (FMI 3)."""
        if self.fmi_version == 3:
            return [self.variables.index(v) + 1]
        base = self.slots[v.name] + (1 if v.type == "Float64" else self.n_float + 1)
        return list(range(base, base + v.size))

    def variable(self, name: str) -> Variable:
        return next(v for v in self.variables if v.name == name)


def slot_macro(name: str) -> str:
    """The C macro of a variable's first slot: ``SLOT_<name>``, a character a C identifier
    cannot hold an underscore (``plant.q``: ``SLOT_plant_q``)."""
    return "SLOT_" + re.sub(r"\W", "_", name)


def _c_double(x: float) -> str:
    if math.isinf(x):
        return "HUGE_VAL" if x > 0 else "-HUGE_VAL"
    text = repr(float(x))
    return text if any(c in text for c in ".en") else text + ".0"


def _c_array(ctype: str, name: str, values: list[str]) -> str:
    values = values or ["0"]  # C99 has no empty arrays
    return f"static const {ctype} {name}[{len(values)}] = {{{', '.join(values)}}};\n"


def config_header(layout: Layout, identifier: str, token: str) -> str:
    """config.h: identifier, token, slots, start values, limits and the variable table."""
    kinds = {"parameter": "KIND_PARAMETER", "input": "KIND_INPUT", "output": "KIND_OUTPUT"}
    kind_of = lambda v: "KIND_STATE_OUTPUT" if v.causality == "output" and v.start else kinds[v.causality]
    f_start, f_min, f_max, n_start, n_min, n_max = [], [], [], [], [], []
    lines = [f"/* generated by blocks.fmu for {identifier} (FMI {layout.fmi_version}); do not edit */\n",
             f"#define MODEL_IDENTIFIER {identifier}\n",
             f'#define MODEL_NAME "{identifier}"\n',
             f'#define INSTANTIATION_TOKEN "{token}"\n',
             f"#define N_FLOAT {layout.n_float}\n",
             f"#define N_INT {layout.n_int}\n"]
    for v in layout.variables:
        lines.append(f"#define {slot_macro(v.name)} {layout.slots[v.name]} /* {v.type}[{v.size}] */\n")
        start = v.start or (0,) * v.size
        lo = -math.inf if v.minimum is None else v.minimum
        hi = math.inf if v.maximum is None else v.maximum
        if v.type == "Float64":
            f_start += [_c_double(s) for s in start]
            f_min += [_c_double(lo)] * v.size
            f_max += [_c_double(hi)] * v.size
        else:
            n_start += [str(int(s)) for s in start]
            n_min += [str(int(max(lo, -2**31)))] * v.size
            n_max += [str(int(min(hi, 2**31 - 1)))] * v.size
    lines += [_c_array("double", "FLOAT_START", f_start), _c_array("double", "FLOAT_MIN", f_min),
              _c_array("double", "FLOAT_MAX", f_max), _c_array("int", "INT_START", n_start),
              _c_array("int", "INT_MIN_VALUE", n_min), _c_array("int", "INT_MAX_VALUE", n_max)]
    rows = []
    if layout.fmi_version == 3:
        rows.append('    {0, TYPE_FLOAT64, 0, 1, KIND_TIME, "time"}')
    for v in layout.variables:
        ctype = "TYPE_FLOAT64" if v.type == "Float64" else "TYPE_INT32"
        vrs = layout.value_references(v)
        if layout.fmi_version == 3:
            rows.append(f'    {{{vrs[0]}, {ctype}, {layout.slots[v.name]}, {v.size}, {kind_of(v)}, "{v.name}"}}')
        else:
            for i, (vr, label) in enumerate(zip(vrs, v.element_names())):
                rows.append(f'    {{{vr}, {ctype}, {layout.slots[v.name] + i}, 1, {kind_of(v)}, "{label}"}}')
    lines.append("static const VarInfo VARS[] = {\n" + ",\n".join(rows) + "\n};\n")
    return "".join(lines)
