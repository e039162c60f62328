"""What a system's components offer: their parameters, inputs and outputs, read from the model descriptions.

`describe` backs ``quadcosim describe``.
"""

from __future__ import annotations

from pathlib import Path

from .engine.loading import load, model_description_of

#: The order in which a component's variables are listed.
CAUSALITIES = ("parameter", "input", "output")


def describe(system: Path | str) -> dict[str, dict[str, object]]:
    """Every component of ``system`` (an ``.ssp`` or SSD): its description and its variables.

    Each variable is a dict of ``name``, ``causality``, ``type``, ``unit``,
    ``start``, ``min``, ``max``, ``variability`` and ``description``, as its
    FMU's model description declares them (None where it declares nothing).
    """
    components = {}
    with load(system, running=False) as loaded:
        for name, spec in loaded.structure.components.items():
            md = model_description_of(name, spec)
            variables = [{"name": v.name, "causality": v.causality, "type": v.type, "unit": v.unit,
                          "start": _number(v.start, v.type), "min": _number(v.min, v.type),
                          "max": _number(v.max, v.type), "variability": v.variability,
                          "description": v.description}
                         for v in md.modelVariables if v.causality in CAUSALITIES]
            variables.sort(key=lambda v: CAUSALITIES.index(v["causality"]))
            components[name] = {"model": md.modelName, "description": md.description, "variables": variables}
    return components


def _number(text: object, kind: str) -> object:
    """A start, min or max value as a number of the variable's type (fmpy gives strings or numbers)."""
    if text is None:
        return None
    if kind == "Boolean":
        return str(text).lower() in ("true", "1")
    return int(float(text)) if kind == "Integer" else float(text)


def as_text(components: dict[str, dict[str, object]]) -> str:
    """The `describe` table, one block per component."""
    lines = []
    for name, component in components.items():
        lines.append(f"{name} ({component['model']}): {component['description'] or ''}")
        for causality in CAUSALITIES:
            rows = [v for v in component["variables"] if v["causality"] == causality]
            if not rows:
                continue
            lines.append(f"  {causality}s:")
            for v in rows:
                # FMI's min and max, as declared; a stricter rule ("must be > 0") is in the description
                bounds = (f"[{v['min']}, {v['max']}]" if v["min"] is not None and v["max"] is not None
                          else f"min {v['min']}" if v["min"] is not None
                          else f"max {v['max']}" if v["max"] is not None else "")
                start = "" if v["start"] is None else repr(v["start"])
                lines.append(f"    {v['name']:22s} {v['type']:8s} {v['unit'] or '':7s} {start:>10s} {bounds:>9s} "
                             f"{v['variability']:10s} {v['description'] or ''}")
    return "\n".join(lines)
