"""An FMU's variables, their value slots and references, and the C table (config.h) the
wrapper reads them from.

One :class:`Variable` is one port or parameter of the model, scalar or an array. FMI 2 sees
each element as its own scalar variable named ``name[i]`` (structured naming, 1-based); FMI 3
sees one array variable. Float64 values live in one array ``f[]`` of the instance, Int32 values
in ``n[]``, each variable in consecutive slots. A model-exchange FMU's continuous states are
outputs (with a start value, or calculated from parameters), their derivatives and event
indicators calculated locals (:class:`Exchange` says which).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

CAUSALITIES = ("parameter", "input", "output", "local")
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
    "1/s": {"s": -1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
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
    means it depends on the state only. A ``local`` (Float64, no start) is calculated by the
    model: a state derivative or an event indicator of a model-exchange FMU.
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
        if self.causality == "local":
            if self.type != "Float64" or self.start or self.depends_on:
                raise ValueError(f"{self.name}: a local is a calculated Float64, without a start "
                                 "value or input dependencies")
        elif self.causality != "output" or self.start:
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
        if self.causality == "local":
            return "calculated"
        return "exact" if self.causality == "parameter" else None

    def element_names(self) -> list[str]:
        """FMI 2 scalar names: ``tau[1]``.. for an array, the plain name for a scalar."""
        if self.size == 1:
            return [self.name]
        derivative = re.fullmatch(r"der\((.+)\)", self.name)  # der(x[1]), not der(x)[1]
        if derivative:
            return [f"der({derivative.group(1)}[{i}])" for i in range(1, self.size + 1)]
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
    cannot hold an underscore (``plant.q``: ``SLOT_plant_q``, ``der(h)``: ``SLOT_der_h``)."""
    return "SLOT_" + re.sub(r"\W", "_", name).strip("_")


@dataclass(frozen=True)
class Exchange:
    """A model's model-exchange interface: its continuous states as (state, derivative)
    variable pairs, the state a Float64 output (with a start value: initial="exact", the
    importer may set it; without: initial="calculated", the model starts it from its
    parameters), the derivative a local of the same size; and its event indicators, locals
    (an event is where one changes sign)."""

    states: tuple[tuple[str, str], ...] = ()
    event_indicators: tuple[str, ...] = ()

    def check(self, variables: tuple[Variable, ...]) -> None:
        """ValueError naming the first state, derivative or indicator that is not as above."""
        by_name = {v.name: v for v in variables}
        position = {v.name: i for i, v in enumerate(variables)}
        for state, derivative in self.states:
            x, dx = by_name.get(state), by_name.get(derivative)
            if x is None or x.causality != "output" or x.type != "Float64":
                raise ValueError(f"continuous state {state!r} must be a Float64 output")
            if dx is None or dx.causality != "local" or dx.size != x.size:
                raise ValueError(f"derivative {derivative!r} of {state!r} must be a local of size {x.size}")
            if position[derivative] < position[state]:  # FMI 2's derivative attribute points back
                raise ValueError(f"derivative {derivative!r} must be declared after its state {state!r}")
        for name in self.event_indicators:
            if name not in by_name or by_name[name].causality != "local":
                raise ValueError(f"event indicator {name!r} must be a local")

    def slots(self, layout: Layout) -> dict[str, list[int]]:
        """f[] slots of every state, derivative and indicator element, in FMI's order."""
        def of(names):
            return [layout.slots[n] + i for n in names for i in range(layout.variable(n).size)]
        return {"STATE_SLOTS": of(s for s, _ in self.states),
                "DERIVATIVE_SLOTS": of(d for _, d in self.states),
                "INDICATOR_SLOTS": of(self.event_indicators)}


def _c_double(x: float) -> str:
    if math.isinf(x):
        return "HUGE_VAL" if x > 0 else "-HUGE_VAL"
    text = repr(float(x))
    return text if any(c in text for c in ".en") else text + ".0"


def _c_array(ctype: str, name: str, values: list[str]) -> str:
    values = values or ["0"]  # C99 has no empty arrays
    return f"static const {ctype} {name}[{len(values)}] = {{{', '.join(values)}}};\n"


def config_header(layout: Layout, identifier: str, token: str, co_simulation: bool = True,
                  exchange: Exchange | None = None) -> str:
    """config.h: identifier, token, interfaces, slots, start values, limits and the variable
    table; with ``exchange`` (model exchange) the slots of its states, derivatives and event
    indicators."""
    kinds = {"parameter": "KIND_PARAMETER", "input": "KIND_INPUT", "output": "KIND_OUTPUT",
             "local": "KIND_LOCAL"}
    kind_of = lambda v: "KIND_STATE_OUTPUT" if v.causality == "output" and v.start else kinds[v.causality]
    f_start, f_min, f_max, n_start, n_min, n_max = [], [], [], [], [], []
    lines = [f"/* generated by blocks.fmu for {identifier} (FMI {layout.fmi_version}); do not edit */\n",
             f"#define MODEL_IDENTIFIER {identifier}\n",
             f'#define MODEL_NAME "{identifier}"\n',
             f'#define INSTANTIATION_TOKEN "{token}"\n',
             f"#define N_FLOAT {layout.n_float}\n",
             f"#define N_INT {layout.n_int}\n",
             f"#define HAS_CO_SIMULATION {int(co_simulation)}\n",
             f"#define HAS_MODEL_EXCHANGE {int(exchange is not None)}\n"]
    if exchange is not None:
        slots = exchange.slots(layout)
        lines += [f"#define N_STATES {len(slots['STATE_SLOTS'])}\n",
                  f"#define N_EVENT_INDICATORS {len(slots['INDICATOR_SLOTS'])}\n"]
        lines += [_c_array("int", name, [str(i) for i in values]) for name, values in slots.items()]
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
