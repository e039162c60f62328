"""The FMI 2.0 and 3.0 model descriptions of an `Interface`, as both builds write them.

`model_description` writes the variables with their units, start values and
rules' ranges, the unit definitions, the log categories and the ModelStructure
(each output's dependencies on inputs, and the initial unknowns' on start
values); for Model Exchange, the continuous states, their derivatives and the
event indicators after the interface's variables (`state_names`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from xml.etree.ElementTree import Element, SubElement

from .interface import UNITS, Interface, Kind

#: The log categories every quadcosim FMU declares.
LOG_CATEGORIES = {
    "logStatusWarning": "Log messages with fmi2Warning status.",
    "logStatusDiscard": "Log messages with fmi2Discard status.",
    "logStatusError": "Log messages with fmi2Error status.",
    "logStatusFatal": "Log messages with fmi2Fatal status.",
    "logAll": "Log all messages.",
}


def start_text(kind: Kind, value: float | int | bool) -> str:
    """A start value as the model description writes it."""
    if kind == "Boolean":
        return str(bool(value)).lower()
    return str(int(value)) if kind == "Integer" else f"{float(value):.16g}"


#: The name of FMI 3.0's independent variable; its value reference follows every other variable's.
TIME = "time"


def rate_unit(unit: str) -> str:
    """The unit of the time derivative of a quantity in ``unit`` (one of `UNITS`)."""
    exponents = {**UNITS[unit], "s": UNITS[unit].get("s", 0) - 1}
    for name, candidate in UNITS.items():
        if {k: e for k, e in candidate.items() if e} == {k: e for k, e in exponents.items() if e} and \
                name.startswith(unit.split("/")[0]):
            return name
    raise ValueError(f"unit {unit!r} has no rate among {sorted(UNITS)}")


def state_names(output: str) -> tuple[str, str]:
    """The names of a continuous state that holds the value of ``output``, and of its derivative."""
    return f"state.{output}", f"der(state.{output})"


@dataclass(frozen=True)
class EventIndicator:
    """A Model Exchange event indicator: a local Real whose sign change is a state event."""

    name: str
    unit: str
    description: str

#: The element of each kind of variable, by FMI version.
_TYPE_ELEMENTS = {2: {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean"},
                  3: {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}}


def model_description(interface: Interface, *, guid: str, generation_tool: str, needs_execution_tool: bool,
                      source_files: Sequence[str] = (), starts: Mapping[str, object] | None = None,
                      version: str = "0.1.0", fmi_version: int = 2, states: Sequence[str] = (),
                      model_exchange: bool = False, event_indicators: Sequence[EventIndicator] = (),
                      directional_derivatives: bool = False) -> Element:
    """The FMI 2.0 (or, with ``fmi_version=3``, 3.0) co-simulation model description of ``interface``; with
    ``model_exchange``, of Model Exchange too.

    ``starts`` replaces declared start values.  Every Real has its unit, with
    the `UnitDefinitions` they use.  The admissible range is written as far as
    FMI's inclusive bounds can say it (an Integer's choices as min and max, a
    rule as ``min="0"``; "> 0" is added to the description).  The
    ModelStructure lists each output's feed-through in ``Outputs`` and what its
    initial value depends on in ``InitialUnknowns``.

    The two versions say the same in their own words: FMI 3.0 names the GUID
    the ``instantiationToken``, writes a variable as one element of its type
    (Real is ``Float64``, Integer ``Int32``), refers to variables by value
    reference where FMI 2.0 counts their position from 1, and lists the
    ``source_files`` in ``sources/buildDescription.xml`` instead.  FMI 3.0
    also declares the independent variable, `TIME`.

    ``states`` names the outputs whose values the continuous states hold, in
    the order of the states; each state and its derivative are local variables
    (`state_names`), with the value references after the interface's, the
    states' first.  The ``event_indicators`` are local variables after them
    (FMI 3.0's ``EventIndicator`` elements name them; FMI 2.0 counts them).
    ``directional_derivatives`` declares that the FMU provides them.
    """
    if fmi_version not in _TYPE_ELEMENTS:
        raise ValueError(f"FMI version {fmi_version!r} is not 2 or 3")
    fmi3 = fmi_version == 3
    starts = {**interface.start_values(), **(starts or {})}
    root = Element("fmiModelDescription", fmiVersion=f"{fmi_version}.0", modelName=interface.model_name,
                   **{"instantiationToken" if fmi3 else "guid": guid}, generationTool=generation_tool,
                   variableNamingConvention="structured", description=interface.description,
                   author="quadcosim developers", license="MIT", version=version)
    if model_exchange and not fmi3:
        root.set("numberOfEventIndicators", str(len(event_indicators)))
    state = "FMUState" if fmi3 else "FMUstate"
    shared = {"modelIdentifier": interface.model_name, "needsExecutionTool": str(needs_execution_tool).lower(),
              "canBeInstantiatedOnlyOncePerProcess": "false", f"canGetAndSet{state}": "true",
              f"canSerialize{state}": "true"}
    if not fmi3:
        shared["canNotUseMemoryManagementFunctions"] = "true"
    if directional_derivatives:
        shared["providesDirectionalDerivatives" if fmi3 else "providesDirectionalDerivative"] = "true"
    cosimulation = {**shared, "canHandleVariableCommunicationStepSize": "true"}
    if fmi3:
        cosimulation.update(hasEventMode="false", providesIntermediateUpdate="false")
    else:
        cosimulation["canInterpolateInputs"] = "false"
    exchange = {**shared, **({"needsCompletedIntegratorStep": "false", "providesEvaluateDiscreteStates": "false"}
                             if fmi3 else {"completedIntegratorStepNotNeeded": "true"})}
    kinds = [("ModelExchange", exchange)] if model_exchange else []
    for tag, attributes in [*kinds, ("CoSimulation", cosimulation)]:
        kind = SubElement(root, tag, attributes)
        if source_files and not fmi3:
            files = SubElement(kind, "SourceFiles")
            for name in source_files:
                SubElement(files, "File", name=name)

    units = SubElement(root, "UnitDefinitions")
    used = ({v.unit for v in interface.variables if v.unit is not None} | {e.unit for e in event_indicators}
            | {rate_unit(interface[n].unit) for n in states})
    for name in sorted(used | ({"s"} if fmi3 else set())):
        SubElement(SubElement(units, "Unit", name=name), "BaseUnit", {si: str(e) for si, e in UNITS[name].items()})
    categories = SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES.items():
        SubElement(categories, "Category", name=name, description=text.replace("fmi2", f"fmi{fmi_version}"))
    SubElement(root, "DefaultExperiment", startTime="0.0", stopTime=str(interface.stop_time),
               stepSize=str(interface.step_size))

    variables = SubElement(root, "ModelVariables")
    element = _TYPE_ELEMENTS[fmi_version]
    for vr, v in enumerate(interface.variables):
        description = f"{v.description} (must be > 0)" if v.rule == "> 0" and not v.choices else v.description
        common = {"name": v.name, "valueReference": str(vr), "description": description, "causality": v.causality,
                  "variability": v.variability}
        attributes = {}
        if v.causality != "output":
            attributes["start"] = start_text(v.kind, starts.get(v.name, v.start))
        if v.unit is not None:
            attributes["unit"] = v.unit
        if v.choices:
            attributes.update(min=str(min(v.choices)), max=str(max(v.choices)))
        elif v.rule in ("> 0", ">= 0"):
            attributes["min"] = "0"
        _variable(variables, element[v.kind], common, attributes, fmi3)
    # the continuous states, then their derivatives, after the interface's variables
    n, n_states = len(interface.variables), len(states)
    state_references = range(n, n + n_states)
    derivative_references = range(n + n_states, n + 2 * n_states)
    # FMI 2.0 refers to a variable by its position in ModelVariables, from 1; FMI 3.0 by its value reference
    position = (lambda vr: vr) if fmi3 else (lambda vr: vr + 1)
    local = {"causality": "local", "variability": "continuous"}
    for k, output in enumerate(states):
        _variable(variables, element["Real"], {"name": state_names(output)[0], "valueReference": str(n + k),
                  "description": f"Continuous state {k}, which holds the value of output {output}", **local},
                  {"unit": interface[output].unit}, fmi3)
    for k, output in enumerate(states):
        state, derivative = state_names(output)
        _variable(variables, element["Real"], {"name": derivative, "valueReference": str(n + n_states + k),
                  "description": f"Time derivative of {state}", **local},
                  {"unit": rate_unit(interface[output].unit), "derivative": str(position(n + k))}, fmi3)
    indicator_references = range(n + 2 * n_states, n + 2 * n_states + len(event_indicators))
    for vr, e in zip(indicator_references, event_indicators):
        _variable(variables, element["Real"], {"name": e.name, "valueReference": str(vr), "description": e.description,
                  **local}, {"unit": e.unit}, fmi3)
    if fmi3:  # FMI 3.0 declares the independent variable, with the value reference after every other one
        SubElement(variables, "Float64", name=TIME, valueReference=str(n + 2 * n_states + len(event_indicators)),
                   description="Simulation time", causality="independent", variability="continuous", unit="s")

    structure = SubElement(root, "ModelStructure")
    sections = {name: (structure, name, "valueReference") if fmi3 else
                (SubElement(structure, name), "Unknown", "index")
                for name in (("Output", "ContinuousStateDerivative", "InitialUnknown") if fmi3 else
                             ("Outputs", "Derivatives", "InitialUnknowns"))}
    outputs, derivatives, initial = sections.values()

    def unknown(section: tuple[Element, str, str], vr: int, depends: Iterable[str] | None = None) -> None:
        parent, tag, key = section
        attributes = {key: str(position(vr))}
        if depends is not None:  # else it depends on every known
            attributes["dependencies"] = " ".join(map(str, sorted(position(interface.index[n]) for n in depends)))
        SubElement(parent, tag, attributes)
    for v in interface.outputs:
        unknown(outputs, interface.index[v.name], v.depends)
    for vr in derivative_references:
        unknown(derivatives, vr)
    for v in interface.outputs:
        unknown(initial, interface.index[v.name], v.initial_depends)
    for vr, output in zip(state_references, states):  # a state starts where its output does
        unknown(initial, vr, interface[output].initial_depends)
    for vr in derivative_references:
        unknown(initial, vr)
    if fmi3 and model_exchange:
        for vr in indicator_references:
            unknown((structure, "EventIndicator", "valueReference"), vr)
    for section in list(structure):  # FMI 2.0's sections hold at least one Unknown
        if not fmi3 and len(section) == 0:
            structure.remove(section)
    return root


def _variable(variables: Element, element: str, common: Mapping[str, str], attributes: Mapping[str, str],
              fmi3: bool) -> None:
    """A variable of ModelVariables: one element in FMI 3.0, a ScalarVariable holding its type's in 2.0."""
    if fmi3:
        SubElement(variables, element, {**common, **attributes})
    else:
        SubElement(SubElement(variables, "ScalarVariable", common), element, attributes)
