"""The page's plots, as Plotly figures written as plain dicts (``{"data": [...], "layout": {...}}``): a run's
panels, chosen signals, and Fig. 2's loop as a diagram.

Each curve is thinned as the PNG figures are (`quadcosim.orchestrator.figures.kept_points`): a curve
against time keeps each pixel column's first, last, lowest and highest points, so a peak drawn is the run's
own value, to the bit.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..engine.result import Result
from ..experiments import INTERACTION_SIGNALS, PATH_SIGNALS, push_start
from ..figures import kept_points

#: The pixels a panel's curves are thinned for: wider than any screen's panel, so zooming in shows detail.
COLUMNS, ROWS = 800, 500

#: A run's panels with a push (Figs. 6-8) and without (Figs. 3, 4): a title and its curves, each a label, the
#: signal (a leading "-" draws its negative) and its dash; ``pin``: drawn again when the run is pinned.
PUSH_PANELS = {
    "x [m]": (("x_d desired", "trajectory.xd", "dot"), ("x_r reference", "admittance.xr", "dash"),
              ("x vehicle", "plant.x", "solid")),
    "y [m]": (("y_d desired", "trajectory.yd", "dot"), ("y_r reference", "admittance.yr", "dash"),
              ("y vehicle", "plant.y", "solid")),
    "force [N]": (("Fx push", "human.Fx", "dot"), ("Fx estimated", "estimator.Fx", "solid"),
                  ("Fy push", "human.Fy", "dot"), ("Fy estimated", "estimator.Fy", "solid")),
}
PATH_PANELS = {
    "x [m]": (("x_r reference", "admittance.xr", "dash"), ("x vehicle", "plant.x", "solid")),
    "y [m]": (("y_r reference", "admittance.yr", "dash"), ("y vehicle", "plant.y", "solid")),
    "altitude −z [m]": (("altitude reference", "-admittance.zr", "dash"), ("altitude", "-plant.z", "solid")),
}
#: The curves a pinned run keeps: the vehicle's and the estimate's.
PINNED = {"plant.x", "plant.y", "-plant.z", "estimator.Fx", "estimator.Fy"}
#: Each curve's colour, by signal, so that a push and its estimate share one (as the PNG figures do).
COLOURS = {"trajectory": "#7f7f7f", "admittance": "#1f77b4", "plant": "#ff7f0e", "x": "#2ca02c", "y": "#d62728"}

_GRID = {"x [m]": (0, 1), "y [m]": (1, 1), "force [N]": (0, 0), "altitude −z [m]": (0, 0)}


def _signal(result: Result, signal: str) -> np.ndarray:
    return -result[signal[1:]] if signal.startswith("-") else result[signal]


def _colour(signal: str) -> str:
    component, _, variable = signal.lstrip("-").partition(".")
    return COLOURS[variable[-1]] if component in ("human", "estimator") else COLOURS.get(component, "#9467bd")


def _line(x: np.ndarray, y: np.ndarray, by_column: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """``x`` and ``y`` thinned for `COLUMNS` × `ROWS` pixels (`kept_points`).  As arrays, which Plotly's JSON
    encoder writes whole (a list it walks item by item)."""
    points = np.column_stack([x, y]).astype(float)
    if len(points) < 2:
        return points[:, 0], points[:, 1]
    ranges = points.max(axis=0) - points.min(axis=0)
    ranges[ranges == 0] = 1.0  # a constant stays drawn by its ends (and each pixel column's)
    keep = kept_points(points, ranges / (COLUMNS, ROWS), points[0, 0], by_column)
    return points[keep, 0], points[keep, 1]


def _trace(name: str, x: np.ndarray, y: np.ndarray, axis: int, unit: str, signal: str, dash: str,
           x_unit: str = "s", x_name: str = "t") -> dict:
    suffix = "" if axis == 1 else str(axis)
    return {"type": "scatter", "mode": "lines", "name": name, "x": x, "y": y, "xaxis": f"x{suffix}",
            "yaxis": f"y{suffix}", "line": {"dash": dash, "color": _colour(signal), "width": 1.6},
            "meta": {"signal": signal, "pin": signal in PINNED},
            "hovertemplate": f"{name}: %{{y:.6g}} {unit}<br>{x_name} = %{{x:.4g}} {x_unit}<extra></extra>"}


def run_figure(result: Result, title: str) -> dict:
    """A run's four panels: x, y and the force (or the altitude) against time, and the path in the x-y plane.
    An empty figure, titled with what is missing, for a system without Fig. 2's signals."""
    pushed = all(f"human.F{a}" in result.names for a in "xyz") and push_start(result) is not None
    needed = INTERACTION_SIGNALS if pushed else PATH_SIGNALS
    missing = [name for name in needed if name not in result.names]
    if missing:
        return {"data": [], "layout": {"title": {"text": f"no panels: this system has no {', '.join(missing)} "
                                                         "(plot its signals from the diagram below)"}}}
    panels = PUSH_PANELS if pushed else PATH_PANELS
    data, layout = [], {}
    for axis, (panel, curves) in enumerate(panels.items(), start=1):
        unit = panel[panel.index("[") + 1:-1]
        for name, signal, dash in curves:
            data.append(_trace(name, *_line(result.time, _signal(result, signal)), axis, unit, signal, dash))
        column, row = _GRID[panel]
        suffix = "" if axis == 1 else str(axis)
        layout[f"xaxis{suffix}"] = {"domain": _domain(column), "anchor": f"y{suffix}", "title": {"text": "t [s]"},
                                    **({"matches": "x"} if axis > 1 else {})}
        layout[f"yaxis{suffix}"] = {"domain": _domain(row), "anchor": f"x{suffix}", "title": {"text": panel}}
    path = len(panels) + 1
    references = (("desired", "trajectory.xd", "trajectory.yd", "dot"),) if pushed else ()
    for name, x, y, dash in (*references, ("reference", "admittance.xr", "admittance.yr", "dash"),
                             ("vehicle path", "plant.x", "plant.y", "solid")):
        trace = _trace(name, *_line(result[x], result[y], by_column=False), path, "m", x, dash, "m", "x")
        trace["hovertemplate"] = f"{name}: x = %{{x:.4g}} m, y = %{{y:.4g}} m<extra></extra>"
        data.append(trace)
    layout[f"xaxis{path}"] = {"domain": _domain(1), "anchor": f"y{path}", "title": {"text": "x [m]"}}
    layout[f"yaxis{path}"] = {"domain": _domain(0), "anchor": f"x{path}", "title": {"text": "y [m]"},
                              "scaleanchor": f"x{path}"}
    layout.update(title={"text": title.replace("\n", "<br>"), "font": {"size": 13}, "y": 0.99, "yanchor": "top"},
                  height=660, margin={"l": 60, "r": 20, "t": 110, "b": 50}, hovermode="closest", uirevision="run",
                  legend={"orientation": "h", "y": 1.04, "yanchor": "bottom", "font": {"size": 11}})
    return {"data": data, "layout": layout}


def _domain(index: int) -> list[float]:
    return [0.0, 0.46] if index == 0 else [0.56, 1.0]


def signals_figure(result: Result, names: Sequence[str]) -> dict:
    """``names`` against time, a panel per unit (as ``quadcosim plot``)."""
    by_unit: dict[str, list[str]] = {}
    for name in names:
        by_unit.setdefault(result.units.get(name, ""), []).append(name)
    data, layout, rows = [], {}, max(1, len(by_unit))
    for axis, (unit, listed) in enumerate(by_unit.items(), start=1):
        suffix = "" if axis == 1 else str(axis)
        for name in listed:
            trace = _trace(name, *_line(result.time, result[name]), axis, unit, name, "solid")
            trace["line"].pop("color")
            data.append(trace)
        top = 1 - (axis - 1) / rows
        layout[f"yaxis{suffix}"] = {"domain": [top - 1 / rows + 0.08, top], "anchor": f"x{suffix}",
                                    "title": {"text": f"[{unit}]" if unit else "(no unit)"}}
        layout[f"xaxis{suffix}"] = {"anchor": f"y{suffix}", "title": {"text": "t [s]"},
                                    **({"matches": "x"} if axis > 1 else {})}
    layout.update(height=160 + 220 * rows, margin={"l": 60, "r": 20, "t": 30, "b": 50}, showlegend=True)
    return {"data": data, "layout": layout}


#: Where Fig. 2 draws each of its blocks (the loop left to right, the trajectory above it so that its yaw
#: passes over the admittance, the human above the vehicle, the estimator under it); a block of another name
#: stands on a row below.
PLACES = {"trajectory": (0.0, 1.9), "admittance": (2.0, 1.0), "controller": (4.0, 1.0), "plant": (6.0, 1.0),
          "human": (6.0, 2.3), "estimator": (4.0, -0.4)}
_HALF = (0.62, 0.32)  # a block's half width and half height


def diagram(connections: Sequence[tuple[str, str, str, str]], components: Sequence[str]) -> dict:
    """Fig. 2 as a diagram: a box per component, an arrow per pair of components that a connection joins,
    labelled with the signals it carries (``connections``: source component, output, target component,
    input).  Each box answers a click with its component's name (``customdata``)."""
    places = dict(PLACES)
    others = [c for c in components if c not in places]
    for k, name in enumerate(others):
        places[name] = (2.0 * k, -1.8)
    joined: dict[tuple[str, str], list[str]] = {}
    for source, output, target, _ in connections:
        joined.setdefault((source, target), []).append(output)
    shapes, annotations = [], []
    for name in components:
        x, y = places[name]
        shapes.append({"type": "rect", "x0": x - _HALF[0], "x1": x + _HALF[0], "y0": y - _HALF[1],
                       "y1": y + _HALF[1], "line": {"color": "#1f4e79"}, "fillcolor": "#e8f0fa", "layer": "below"})
    for (source, target), outputs in joined.items():
        (x0, y0), (x1, y1) = _edge(places[source], places[target]), _edge(places[target], places[source])
        shown = ", ".join(outputs[:3]) + (f", … ({len(outputs)})" if len(outputs) > 3 else "")
        annotations.append({"x": x1, "y": y1, "ax": x0, "ay": y0, "xref": "x", "yref": "y", "axref": "x",
                            "ayref": "y", "showarrow": True, "arrowhead": 2, "arrowwidth": 1.4, "text": "",
                            "arrowcolor": "#555"})
        offset = 0.14 if (target, source) in joined and source < target else -0.14 if (target, source) in joined else 0
        annotations.append({"x": (x0 + x1) / 2, "y": (y0 + y1) / 2 + 0.12 + offset, "text": shown,
                            "showarrow": False, "font": {"size": 10, "color": "#444"},
                            "hovertext": f"{source} → {target}: {', '.join(outputs)}"})
    boxes = {"type": "scatter", "mode": "markers+text", "x": [places[c][0] for c in components],
             "y": [places[c][1] for c in components], "text": list(components), "customdata": list(components),
             "textposition": "middle center", "marker": {"size": 70, "symbol": "square", "opacity": 0.01},
             "hovertemplate": "%{customdata}: click for its parameters<extra></extra>", "name": "blocks"}
    xs = [p[0] for p in places.values()]
    ys = [p[1] for p in places.values()]
    return {"data": [boxes], "layout": {
        "shapes": shapes, "annotations": annotations, "showlegend": False, "height": 380,
        "margin": {"l": 10, "r": 10, "t": 10, "b": 10}, "hovermode": "closest", "clickmode": "event",
        "xaxis": {"visible": False, "range": [min(xs) - 1, max(xs) + 1]},
        "yaxis": {"visible": False, "range": [min(ys) - 0.7, max(ys) + 0.7]}}}


def _edge(start: tuple[float, float], end: tuple[float, float]) -> tuple[float, float]:
    """Where the line from the centre of the box at ``start`` towards ``end`` leaves that box."""
    (x0, y0), (x1, y1) = start, end
    dx, dy = x1 - x0, y1 - y0
    t = min(_HALF[0] / abs(dx) if dx else np.inf, _HALF[1] / abs(dy) if dy else np.inf)
    return x0 + t * dx, y0 + t * dy


def metric_rows(result: Result, metrics: Mapping[str, object], units: Mapping[str, str]) -> list[tuple[str, str]]:
    """Each metric of ``result`` in words with its value and unit ("—" where it has none)."""
    rows = []
    for name, metric in metrics.items():
        try:
            value = float(metric(result))  # type: ignore[operator]
        except Exception:  # a metric of a system without its signals
            value = float("nan")
        shown = "—" if not np.isfinite(value) else f"{value:.4g} {units.get(name, '')}".rstrip()
        rows.append((name.replace("_", " "), shown))
    return rows
