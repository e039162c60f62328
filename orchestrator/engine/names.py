"""Names of the form ``component.parameter``: split, checked, suggested and converted in this one place.

Every entry point resolves names here, against what the components declare:
a run and a sweep against the FMUs' model descriptions (`kinds_of`), the
native build and the reference simulation against the declared interfaces
(`quadcosim.fmus.declarations.parameter_kinds`).  A kinds table maps each
component to its parameters and their FMI types (``"Real"``, ``"Integer"``,
``"Boolean"``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

from .errors import ConfigurationError, suggest

Kinds = Mapping[str, Mapping[str, str]]
#: The range of an FMI 2.0 Integer (a C int), which a host cannot pass beyond.
INT32 = (-2**31, 2**31 - 1)


def kinds_of(variables: Mapping[str, Iterable[object]]) -> dict[str, dict[str, str]]:
    """The kinds table of components' model variables (fmpy's, with ``name``, ``causality`` and ``type``)."""
    return {component: {v.name: v.type for v in vs if v.causality == "parameter"}
            for component, vs in variables.items()}


def split(key: str, components: Iterable[str]) -> tuple[str, str]:
    """``"component.parameter"`` as (component, parameter); refuses a component not in ``components``."""
    component, _, name = key.partition(".")
    if component not in components:
        raise unknown_component(component, components, f" in {key!r}")
    return component, name


def unknown_component(component: str, components: Iterable[str], where: str = "") -> ConfigurationError:
    """The error for a component that is not one of ``components``, with the closest names."""
    return ConfigurationError(f"unknown component {component!r}{where}{suggest(component, components)} "
                              f"(the components are {', '.join(components)})")


def unknown_parameter(component: str, name: str, parameters: Iterable[str]) -> ConfigurationError:
    """The error for a parameter ``name`` that ``component`` does not have, with the closest names."""
    return ConfigurationError(f"component {component} has no parameter {name!r}{suggest(name, parameters)} "
                              f"('quadcosim describe {component}' lists them)")


def check(keys: Iterable[str], kinds: Kinds) -> list[tuple[str, str]]:
    """Each ``"component.parameter"`` of ``keys`` as (component, parameter), refusing an unknown one."""
    checked = []
    for key in keys:
        component, name = split(key, kinds)
        if name not in kinds[component]:
            raise unknown_parameter(component, name, kinds[component])
        checked.append((component, name))
    return checked


def resolve(values: Mapping[str, object], kinds: Kinds) -> dict[str, dict[str, object]]:
    """Split ``{"component.parameter": value}`` by component, checking names and converting types.

    Values may be strings, as they come from the command line.
    """
    grouped: dict[str, dict[str, object]] = {}
    for key, (component, name) in zip(values, check(values, kinds)):
        grouped.setdefault(component, {})[name] = convert(key, kinds[component][name], values[key])
    return grouped


def convert(key: str, kind: str, value: object) -> float | int | bool:
    """``value`` (a string from the command line, or a number) as the FMI type ``kind``, or a clear error."""
    if isinstance(value, bool) and kind != "Boolean":  # an SSV's ssv:Boolean, which Python's int would take
        raise ConfigurationError(f"parameter {key} = {value!r} is a Boolean, and the parameter is {kind}")
    try:
        if kind == "Boolean":
            if isinstance(value, str):
                if value.lower() not in ("true", "false", "1", "0"):
                    raise ValueError
                return value.lower() in ("true", "1")
            return bool(value)
        if kind == "Integer":
            number = float(value)
            if not (math.isfinite(number) and number == int(number) and INT32[0] <= number <= INT32[1]):
                raise ValueError
            return int(number)
        return float(value)
    except (TypeError, ValueError):
        what = {"Integer": f"an Integer from {INT32[0]} to {INT32[1]}",
                "Boolean": "a Boolean: true, false, 1 or 0"}.get(kind, f"a valid {kind}")
        raise ConfigurationError(f"parameter {key} = {value!r} is not {what}") from None
