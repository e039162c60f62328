"""An FMU's interface as data: its variables, their units, rules and dependencies.

A component declares an `Interface` once (``declarations.py``).  From it come
the pythonfmu registration (``slave.py``), both builds' ``modelDescription.xml``
(``model_description.py``), the native build's headers (``native/``), the
connectors of the system structure (``ssp``) and the columns of the reference
simulation (``orchestrator/reference.py``).

A variable's value reference is its position in `Interface.variables`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal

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
