"""An FMU's interface as data: its variables, and the FMI 2.0 and 3.0 model descriptions written from them.

A component declares an `Interface` once (``declarations.py``).  From it come
the pythonfmu registration (``slave.py``), both builds' ``modelDescription.xml``
(`model_description`), the native build's headers (``native/``), the
connectors of the system structure (``ssp``) and the columns of the reference
simulation (``orchestrator/reference.py``).

A variable's value reference is its position in `Interface.variables`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal
from xml.etree.ElementTree import Element, SubElement

#: The units a quadcosim FMU may use (FMI 2.0 `BaseUnit` exponents).
UNITS = {
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "m2": {"m": 2},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad2": {"rad": 2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "s": {"s": 1},
    "1": {},
    "N.s/m": {"kg": 1, "s": -1},
    "N/m": {"kg": 1, "s": -2},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "rad/s2": {"rad": 1, "s": -2},
    "N/s": {"kg": 1, "m": 1, "s": -3},
    "N.m/s": {"kg": 1, "m": 2, "s": -3},
}
#: The admissibility rules of a parameter (see `require`).
RULES = ("finite", "> 0", ">= 0")
#: The log categories every quadcosim FMU declares.
LOG_CATEGORIES = {
    "logStatusWarning": "Log messages with fmi2Warning status.",
    "logStatusDiscard": "Log messages with fmi2Discard status.",
    "logStatusError": "Log messages with fmi2Error status.",
    "logStatusFatal": "Log messages with fmi2Fatal status.",
    "logAll": "Log all messages.",
}

class ParameterError(ValueError):
    """A parameter value outside its admissible set.

    The message names the parameter and its value.
    """

    def __init__(self, name: str, value: float, rule: str) -> None:
        super().__init__(f"parameter {name} = {value!r} is refused: {rule}")
        self.name, self.value, self.rule = name, value, rule


def require(name: str, value: float, rule: str) -> None:
    """Raise `ParameterError` unless ``value`` satisfies ``rule``.

    ``rule`` is one of ``"finite"``, ``"> 0"``, ``">= 0"``.  Every rule
    implies finiteness.
    """
    number = float(value)
    if not math.isfinite(number):
        raise ParameterError(name, value, "it must be finite")
    if rule == "> 0" and not number > 0:
        raise ParameterError(name, value, "it must be > 0")
    if rule == ">= 0" and not number >= 0:
        raise ParameterError(name, value, "it must be >= 0")


Causality = Literal["parameter", "input", "output"]
Kind = Literal["Real", "Integer", "Boolean"]


@dataclass(frozen=True)
class Variable:
    """One scalar variable of an FMU.

    Parameters carry a ``start``, a ``rule`` (Real and Integer) or ``choices``
    (Integer), and may be ``tunable``; inputs start at 0 and belong to the
    slave's array ``array``; outputs name the inputs they depend on while
    stepping (``depends``, their feed-through) and the variables their initial
    value depends on (``initial_depends``, which includes ``depends``).
    """

    name: str
    causality: Causality
    description: str
    kind: Kind = "Real"
    unit: str | None = None
    start: float | int | bool = 0.0
    rule: str = "finite"
    choices: tuple[int, ...] = ()
    tunable: bool = False
    array: str = ""
    depends: tuple[str, ...] = ()
    initial_depends: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.unit is not None and self.unit not in UNITS:
            raise ValueError(f"unit {self.unit!r} of {self.name} is not one of {sorted(UNITS)}")
        if self.rule not in RULES:
            raise ValueError(f"rule {self.rule!r} of {self.name} is not one of {RULES}")
        if self.choices and self.choices != tuple(range(len(self.choices))):
            # the native FMUs index their choices from 0
            raise ValueError(f"choices {self.choices} of {self.name} must be 0, 1, ... n - 1")

    @property
    def variability(self) -> str:
        if self.causality != "parameter":
            return "continuous"
        return "tunable" if self.tunable else "fixed"


def real(name: str, start: float, unit: str, description: str, rule: str = "finite",
         tunable: bool = False) -> Variable:
    """A Real parameter, admissible by ``rule``."""
    return Variable(name, "parameter", description, "Real", unit, float(start), rule, tunable=tunable)


def integer(name: str, start: int, description: str, choices: Sequence[int] = (), rule: str = "finite",
            tunable: bool = False) -> Variable:
    """An Integer parameter, one of ``choices`` or admissible by ``rule``."""
    return Variable(name, "parameter", description, "Integer", None, int(start), rule, tuple(choices), tunable)


def boolean(name: str, start: bool, description: str) -> Variable:
    """A fixed Boolean parameter."""
    return Variable(name, "parameter", description, "Boolean", None, bool(start))


def inputs(array: str, names: Sequence[str], units: Sequence[str], descriptions: Sequence[str]) -> list[Variable]:
    """Real inputs that the slave holds, in order, in its array ``array``."""
    if not len(names) == len(units) == len(descriptions):
        raise ValueError(f"inputs {array}: {len(names)} names, {len(units)} units, {len(descriptions)} descriptions")
    return [Variable(name, "input", text, "Real", unit, array=array)
            for name, unit, text in zip(names, units, descriptions)]


def output(name: str, unit: str, description: str, depends: Iterable[str] = (),
           initial_depends: Iterable[str] = ()) -> Variable:
    """A Real output; its initial value depends on ``depends`` and ``initial_depends``."""
    depends = tuple(depends)
    return Variable(name, "output", description, "Real", unit, depends=depends,
                    initial_depends=tuple(dict.fromkeys((*depends, *initial_depends))))


@dataclass(frozen=True)
class Interface:
    """What an FMU shows: its name, description, variables and default experiment.

    ``ordered`` holds pairs of parameters (first, second) that must satisfy
    first <= second.  The outputs' values are, in order, those of the slave's
    ``outputs()``.
    """

    model_name: str
    description: str
    variables: tuple[Variable, ...]
    stop_time: float = 20.0
    step_size: float = 1e-3
    ordered: tuple[tuple[str, str], ...] = ()
    index: Mapping[str, int] = field(init=False, repr=False, compare=False)
    parameters: tuple[Variable, ...] = field(init=False, repr=False, compare=False)
    outputs: tuple[Variable, ...] = field(init=False, repr=False, compare=False)
    #: The slave's input arrays, each with the names of its inputs, in order.
    input_arrays: Mapping[str, tuple[str, ...]] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "variables", tuple(self.variables))
        index = {v.name: vr for vr, v in enumerate(self.variables)}
        if len(index) != len(self.variables):
            raise ValueError(f"{self.model_name} declares a variable twice")
        object.__setattr__(self, "index", index)
        object.__setattr__(self, "parameters", tuple(self.of("parameter")))
        object.__setattr__(self, "outputs", tuple(self.of("output")))
        arrays: dict[str, tuple[str, ...]] = {}
        for v in self.of("input"):
            arrays[v.array] = (*arrays.get(v.array, ()), v.name)
        object.__setattr__(self, "input_arrays", arrays)
        for v in self.variables:
            unknown = sorted({n for n in (*v.depends, *v.initial_depends) if n not in index})
            if unknown:
                raise ValueError(f"{self.model_name}.{v.name} depends on undeclared {unknown}")
        for pair in self.ordered:
            if any(index.get(n) is None or self.variables[index[n]].causality != "parameter" for n in pair):
                raise ValueError(f"{self.model_name}: ordered pair {pair} is not of two parameters")

    def extended(self, model_name: str, description: str, variables: Iterable[Variable]) -> Interface:
        """This interface under another name, with ``variables`` after its own."""
        return Interface(model_name, description, (*self.variables, *variables), self.stop_time, self.step_size,
                         self.ordered)

    def __getitem__(self, name: str) -> Variable:
        return self.variables[self.index[name]]

    def of(self, causality: Causality, kind: Kind | None = None) -> list[Variable]:
        """The variables of ``causality`` (and ``kind``), in value-reference order."""
        return [v for v in self.variables if v.causality == causality and kind in (None, v.kind)]

    def check(self, name: str, value: object) -> None:
        """Raise `ParameterError` unless ``value`` is admissible for the parameter ``name`` on its own."""
        v = self[name]
        if v.kind == "Boolean":
            return
        require(name, value, v.rule)
        if v.choices and value not in v.choices:
            raise ParameterError(name, value, f"it must be one of {v.choices}")

    def order_problem(self, values: Mapping[str, object]) -> ParameterError | None:
        """The refusal of the first `ordered` pair that ``values`` (every parameter's) put out of order."""
        for first, second in self.ordered:
            if not values[first] <= values[second]:
                return ParameterError(second, values[second], f"it must be >= {first} = {values[first]!r}")
        return None

    def validate(self, values: Mapping[str, object]) -> None:
        """Raise `ParameterError` for the first inadmissible parameter of ``values`` (every parameter's)."""
        for v in self.parameters:
            self.check(v.name, values[v.name])
        problem = self.order_problem(values)
        if problem:
            raise problem

    def start_values(self) -> dict[str, float | int | bool]:
        """Every parameter's start value."""
        return {v.name: v.start for v in self.parameters}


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
