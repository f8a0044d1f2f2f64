"""modelDescription.xml (FMI 2.0 and 3.0, co-simulation and model exchange) and FMI 3's
buildDescription.xml."""
from __future__ import annotations

import datetime as _dt
import os
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

from .variables import UNITS, Exchange, Layout, Variable

LOG_CATEGORIES = (
    ("logEvents", "initialisation, termination and reset"),
    ("logStatusWarning", "calls that return Warning"),
    ("logStatusDiscard", "rejected values and steps that did not complete"),
    ("logStatusError", "illegal calls and failed initialisation (always logged)"),
    ("logStatusFatal", "unrecoverable failures (always logged)"),
)


@dataclass(frozen=True)
class Provenance:
    """Who made the FMU, when, with what (attributes of <fmiModelDescription>); None: left out."""

    generation_tool: str
    generated_at: str           # ISO 8601 UTC, e.g. 2026-12-22T04:09:10Z
    author: str | None = None
    version: str | None = None
    license: str | None = None

    def attributes(self) -> dict:
        return dict(author=self.author, version=self.version, license=self.license,
                    generationTool=self.generation_tool, generationDateAndTime=self.generated_at)


def build_datetime() -> _dt.datetime:
    """Now in UTC, or the time SOURCE_DATE_EPOCH (s since 1970, UTC) names, so that a build
    can be reproduced (https://reproducible-builds.org/specs/source-date-epoch/)."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
    if epoch.isdigit():
        return _dt.datetime.fromtimestamp(int(epoch), _dt.timezone.utc)
    return _dt.datetime.now(_dt.timezone.utc)


def generation_time() -> str:
    """:func:`build_datetime` in ISO 8601, as generationDateAndTime: 2026-12-22T04:09:10Z."""
    return build_datetime().strftime("%Y-%m-%dT%H:%M:%SZ")


def _attrs(**kw) -> str:
    return "".join(f" {k}={quoteattr(str(v))}" for k, v in kw.items() if v is not None)


def _num(x) -> str:
    return repr(float(x)) if not float(x).is_integer() or abs(x) > 1e15 else str(int(x)) + ".0"


def _units_used(variables) -> list[str]:
    used = {"s"} | {v.unit for v in variables if v.type == "Float64"}
    return [u for u in UNITS if u in used]


def _unit_definitions(variables) -> str:
    out = ["  <UnitDefinitions>\n"]
    for name in _units_used(variables):
        exps = UNITS[name]
        base = f"<BaseUnit{_attrs(**exps)}/>" if exps else ""
        out.append(f"    <Unit name={quoteattr(name)}>{base}</Unit>\n")
    out.append("  </UnitDefinitions>\n")
    return "".join(out)


def _log_categories() -> str:
    rows = "".join(f"    <Category{_attrs(name=n, description=d)}/>\n" for n, d in LOG_CATEGORIES)
    return f"  <LogCategories>\n{rows}  </LogCategories>\n"


def _default_experiment(stop_time: float, step_size: float) -> str:
    return f"  <DefaultExperiment{_attrs(startTime='0.0', stopTime=_num(stop_time), stepSize=repr(step_size))}/>\n"


def _variability(v: Variable) -> str:
    if v.causality == "parameter":
        return "fixed"
    return "continuous" if v.type == "Float64" else "discrete"


def _output_dependencies(v: Variable, exchange: Exchange | None) -> tuple[str, ...]:
    """What an output depends on: its inputs; in a model-exchange FMU also every continuous
    state (the knowns of Continuous-Time Mode, FMI 2 §3.2.2, FMI 3 §2.4.8)."""
    states = tuple(x for x, _ in exchange.states) if exchange is not None else ()
    return tuple(v.depends_on) + states


def _derivative_of(exchange: Exchange | None) -> dict[str, str]:
    return {dx: x for x, dx in exchange.states} if exchange is not None else {}


def fmi2_model_description(layout: Layout, identifier: str, guid: str, description: str,
                           stop_time: float, step_size: float, source_files: list[str],
                           variable_step: bool = True, provenance: Provenance | None = None,
                           co_simulation: bool = True, exchange: Exchange | None = None) -> str:
    """modelDescription.xml for FMI 2.0, structured scalar names (tau[1]..): co-simulation,
    and model exchange where ``exchange`` is given."""
    made = provenance.attributes() if provenance else {}
    indicators = len(exchange.slots(layout)["INDICATOR_SLOTS"]) if exchange is not None else 0
    sources = ("    <SourceFiles>\n" + "".join(f"      <File{_attrs(name=f)}/>\n" for f in source_files)
               + "    </SourceFiles>\n")
    head = ('<?xml version="1.0" encoding="UTF-8"?>\n'
            f"<fmiModelDescription{_attrs(fmiVersion='2.0', modelName=identifier, guid=guid, description=description, **made, variableNamingConvention='structured', numberOfEventIndicators=str(indicators))}>\n")
    if exchange is not None:
        head += (f"  <ModelExchange{_attrs(modelIdentifier=identifier, completedIntegratorStepNotNeeded='false', canGetAndSetFMUstate='true', canSerializeFMUstate='true', providesDirectionalDerivative='false')}>\n"
                 + sources + "  </ModelExchange>\n")
    if co_simulation:
        head += (f"  <CoSimulation{_attrs(modelIdentifier=identifier, canHandleVariableCommunicationStepSize=str(variable_step).lower(), canGetAndSetFMUstate='true', canSerializeFMUstate='true', canInterpolateInputs='false', maxOutputDerivativeOrder='0', canRunAsynchronuously='false', providesDirectionalDerivative='false')}>\n"
                 + sources + "  </CoSimulation>\n")
    derivative_of = _derivative_of(exchange)
    body = [head, _unit_definitions(layout.variables), _log_categories(),
            _default_experiment(stop_time, step_size), "  <ModelVariables>\n"]
    index: dict[str, int] = {}  # element name -> 1-based index in ModelVariables
    for v in layout.variables:
        for i, (name, vr) in enumerate(zip(v.element_names(), layout.value_references(v))):
            index[name] = len(index) + 1
            initial = v.initial
            tag = "Real" if v.type == "Float64" else "Integer"
            attrs = {}
            if v.type == "Float64":
                attrs["unit"] = v.unit
            if v.name in derivative_of:  # the state element's index: declared before it
                attrs["derivative"] = index[layout.variable(derivative_of[v.name]).element_names()[i]]
            if v.start:
                attrs["start"] = _num(v.start[i]) if v.type == "Float64" else str(int(v.start[i]))
            for key, bound in (("min", v.minimum), ("max", v.maximum)):
                if bound is not None:
                    attrs[key] = _num(bound) if v.type == "Float64" else str(int(bound))
            desc = v.description + (f" (element {i + 1})" if v.size > 1 else "")
            body.append(f"    <!-- index {index[name]} -->\n"
                        f"    <ScalarVariable{_attrs(name=name, valueReference=vr, description=desc, causality=v.causality, variability=_variability(v), initial=initial)}>"
                        f"<{tag}{_attrs(**attrs)}/></ScalarVariable>\n")
    body.append("  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n")
    outputs = [v for v in layout.variables if v.causality == "output"]
    for v in outputs:
        deps = " ".join(str(index[n]) for dep in _output_dependencies(v, exchange)
                        for n in layout.variable(dep).element_names())
        for name in v.element_names():
            body.append(f"      <Unknown{_attrs(index=index[name], dependencies=deps)}/>\n")
    body.append("    </Outputs>\n")
    derivatives = [n for v in layout.variables if v.name in derivative_of for n in v.element_names()]
    if derivatives:  # dependencies left out: each may depend on every state and input
        body.append("    <Derivatives>\n" + "".join(
            f"      <Unknown{_attrs(index=index[n])}/>\n" for n in derivatives) + "    </Derivatives>\n")
    # an output with initial="exact" is known, not an initial unknown (and an empty
    # <InitialUnknowns> is not allowed); derivatives are initial unknowns, in index order
    unknowns = sorted([name for v in outputs if v.initial == "calculated" for name in v.element_names()]
                      + derivatives, key=index.get)
    if unknowns:
        body.append("    <InitialUnknowns>\n" + "".join(
            f"      <Unknown{_attrs(index=index[name])}/>\n" for name in unknowns) + "    </InitialUnknowns>\n")
    body.append("  </ModelStructure>\n</fmiModelDescription>\n")
    return "".join(body)


def fmi3_model_description(layout: Layout, identifier: str, token: str, description: str,
                           stop_time: float, step_size: float, variable_step: bool = True,
                           provenance: Provenance | None = None, co_simulation: bool = True,
                           exchange: Exchange | None = None) -> str:
    """modelDescription.xml for FMI 3.0: one array variable per port; co-simulation, and model
    exchange where ``exchange`` is given. A model that steps whole multiples of ``step_size``
    only declares it as fixedInternalStepSize."""
    made = provenance.attributes() if provenance else {}
    fixed_step = None if variable_step else repr(float(step_size))
    head = ('<?xml version="1.0" encoding="UTF-8"?>\n'
            f"<fmiModelDescription{_attrs(fmiVersion='3.0', modelName=identifier, instantiationToken=token, description=description, **made, variableNamingConvention='structured')}>\n")
    if exchange is not None:
        head += f"  <ModelExchange{_attrs(modelIdentifier=identifier, needsCompletedIntegratorStep='true', providesEvaluateDiscreteStates='false', canGetAndSetFMUState='true', canSerializeFMUState='true', providesDirectionalDerivatives='false', providesAdjointDerivatives='false')}/>\n"
    if co_simulation:
        head += f"  <CoSimulation{_attrs(modelIdentifier=identifier, canHandleVariableCommunicationStepSize=str(variable_step).lower(), fixedInternalStepSize=fixed_step, canGetAndSetFMUState='true', canSerializeFMUState='true', hasEventMode='false', providesIntermediateUpdate='false', canReturnEarly='false', maxOutputDerivativeOrder='0', providesDirectionalDerivatives='false', providesAdjointDerivatives='false')}/>\n"
    derivative_of = _derivative_of(exchange)
    vr_of = lambda name: layout.value_references(layout.variable(name))[0]
    body = [head, _unit_definitions(layout.variables), _log_categories(),
            _default_experiment(stop_time, step_size), "  <ModelVariables>\n",
            '    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s" description="simulation time"/>\n']
    for v in layout.variables:
        vr = layout.value_references(v)[0]
        initial = v.initial
        attrs = dict(name=v.name, valueReference=vr, description=v.description, causality=v.causality,
                     variability=_variability(v), initial=initial)
        if v.type == "Float64":
            attrs["unit"] = v.unit
        if v.name in derivative_of:
            attrs["derivative"] = vr_of(derivative_of[v.name])
        for key, bound in (("min", v.minimum), ("max", v.maximum)):
            if bound is not None:
                attrs[key] = _num(bound) if v.type == "Float64" else str(int(bound))
        if v.start:
            attrs["start"] = " ".join(_num(s) if v.type == "Float64" else str(int(s)) for s in v.start)
        dims = f'<Dimension start="{v.size}"/>' if v.size > 1 else ""
        body.append(f"    <{v.type}{_attrs(**attrs)}" + (f">{dims}</{v.type}>\n" if dims else "/>\n"))
    body.append("  </ModelVariables>\n  <ModelStructure>\n")
    outputs = [v for v in layout.variables if v.causality == "output"]
    for v in outputs:
        deps = " ".join(str(vr_of(d)) for d in _output_dependencies(v, exchange))
        body.append(f"    <Output{_attrs(valueReference=vr_of(v.name), dependencies=deps)}/>\n")
    derivatives = [dx for _, dx in exchange.states] if exchange is not None else []
    for name in derivatives:
        body.append(f"    <ContinuousStateDerivative{_attrs(valueReference=vr_of(name))}/>\n")
    # an output with initial="exact" is known; derivatives are initial unknowns
    unknowns = sorted([v.name for v in outputs if v.initial == "calculated"] + derivatives, key=vr_of)
    for name in unknowns:
        body.append(f"    <InitialUnknown{_attrs(valueReference=vr_of(name))}/>\n")
    for name in exchange.event_indicators if exchange is not None else ():
        body.append(f"    <EventIndicator{_attrs(valueReference=vr_of(name))}/>\n")
    body.append("  </ModelStructure>\n</fmiModelDescription>\n")
    return "".join(body)


def fmi3_build_description(identifier: str, source_files: list[str]) -> str:
    """sources/buildDescription.xml: how an importer (``fmpy compile``) rebuilds the binary."""
    files = "".join(f"        <SourceFile{_attrs(name=f)}/>\n" for f in source_files)
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            '<fmiBuildDescription fmiVersion="3.0">\n'
            f"  <BuildConfiguration{_attrs(modelIdentifier=identifier)}>\n"
            '    <SourceFileSet language="C99">\n'
            f"{files}"
            "    </SourceFileSet>\n  </BuildConfiguration>\n</fmiBuildDescription>\n")
