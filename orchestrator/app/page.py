"""The page of ``quadcosim app``: its layout and its callbacks, in Dash.

Dash is Plotly's framework for pages driven from Python, and the one FMPy's own web app uses: its graphs
zoom and show each point's value on hover, and it serves its scripts from the installed packages, so the page
needs nothing from the internet.  The server's side is a `Session`; the browser's side keeps the pinned runs
and overlays them (clientside callbacks, in the strings below), so that pinning costs no round trip.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from dash import ALL, MATCH, Dash, Input, Output, State, dcc, html, no_update

from ...fmus import PLANTS
from .. import metrics
from . import plots
from .session import NOISE, STEP, VEHICLE, Experiment, Parameter, Session

#: The page's controls, by group: the parameters of the shipped system it offers, as ``component.parameter``.
CONTROLS = {
    "Admittance: M, D, K per axis, eqs. (25)-(28)": [f"admittance.{q}{a}" for q in "MDK" for a in "xyz"],
    "Admittance: its form and its switch": ["admittance.track_desired_motion", "admittance.switch_mode",
                                            "admittance.threshold", "admittance.dwell"],
    "The human's push": [*(f"human.amplitude_{a}" for a in "xyz"), "human.t_start", "human.t_end"],
    "Measurement noise": [NOISE, "plant.seed"],
    "Controller": ["controller.acc_feedforward", "controller.reference_rate"],
    "Run": [STEP, VEHICLE],
}
#: A slider's span where the declarations give no maximum (a typed value may go past it).
SPANS = {"admittance.M": (0.1, 10.0), "admittance.D": (0.0, 10.0), "admittance.K": (0.0, 5.0),
         "human.amplitude": (-10.0, 10.0), "admittance.threshold": (0.0, 2.0), "admittance.dwell": (0.0, 2.0),
         STEP: (0.0005, 0.01)}

#: Keep the slider and the number of one parameter together, in the browser.
_SYNC = """function(slider, field) {
    const fromSlider = dash_clientside.callback_context.triggered.some(t => t.prop_id.includes('"slider"'));
    return fromSlider ? [slider, dash_clientside.no_update] : [dash_clientside.no_update, field];
}"""
#: The graph: the pinned runs' curves, faint, under the current run's.
_COMPOSE = """function(current, pinned) {
    if (!current) { return dash_clientside.no_update; }
    const under = [];
    (pinned || []).forEach((run, k) => run.data.forEach(t => under.push(Object.assign({}, t, {
        name: 'pinned ' + run.label + ': ' + t.name, opacity: 0.45, legendgroup: 'pinned' + k,
        line: Object.assign({}, t.line, {dash: 'longdashdot'}), meta: Object.assign({}, t.meta, {pinned: true})}))));
    return {data: under.concat(current.data), layout: current.layout};
}"""
#: Pin the current run (its vehicle's curves), or clear the pins.
_PIN = """function(pin, clear, current, label, pinned) {
    const clicked = dash_clientside.callback_context.triggered.map(t => t.prop_id);
    if (clicked.includes('clear.n_clicks') || !current) { return []; }
    return (pinned || []).concat([{label: label, data: current.data.filter(t => t.meta && t.meta.pin)}]);
}"""


def make_app(session: Session) -> Dash:
    """The Dash app of ``session``'s experiments."""
    app = Dash(__name__, title="quadcosim app", assets_folder=str(Path(__file__).with_name("assets")),
               serve_locally=True, suppress_callback_exceptions=True, update_title=None)
    first = next(iter(session.experiments))
    app.layout = html.Div([
        html.Header([
            html.H1("quadcosim: admittance control of a quadcopter pushed by a human"),
            html.P(f"Every change re-simulates the loop of Fig. 2 with quadcosim's "
                   f"{'native' if session.native else 'pythonfmu'} FMUs."),
        ]),
        html.Div(className="choose", children=[
            html.Label("Experiment", htmlFor="experiment"),
            dcc.Dropdown(id="experiment", options=[{"label": f"{e.name}: {e.title}", "value": e.name}
                                                   for e in session.experiments.values()],
                         value=first, clearable=False),
            html.Button("Published values", id="published", title="the experiment as published: one click away"),
        ]),
        html.Div(className="columns", children=[
            html.Aside(id="controls", className="controls"),
            html.Main([
                html.Div(id="message", className="message", role="status"),
                dcc.Graph(id="graph", config={"displaylogo": False}),
                html.Div(className="actions", children=[
                    html.Button("Pin this run", id="pin", title="keep its curves; the next runs are drawn over them"),
                    html.Button("Clear pins", id="clear"),
                    html.Button("Download SSV", id="download-ssv"),
                    html.Button("Download CSV", id="download-csv"),
                ]),
                html.Div(className="command", children=[
                    html.Span("Run it again: "), html.Code(id="command"),
                    dcc.Clipboard(target_id="command", title="copy the command line"),
                ]),
                html.P("The SSV holds the parameter values and the stop time; the step and the vehicle are the "
                       "command line's.", className="note"),
                html.H2("Metrics of the run"),
                html.Table(id="metrics", className="metrics"),
            ]),
        ]),
        html.H2("Fig. 2: the loop. Click a block for its parameters and signals."),
        dcc.Graph(id="diagram", config={"displayModeBar": False}),
        html.Div(id="block", className="block"),
        dcc.Store(id="run"), dcc.Store(id="label"), dcc.Store(id="pinned", data=[]),
        dcc.Download(id="ssv-file"), dcc.Download(id="csv-file"),
    ])
    _callbacks(app, session)
    return app


def _values(names: list[dict], values: list[object]) -> dict[str, object]:
    """The page's values by parameter name (the controls' ids carry the names)."""
    return {i["name"]: v for i, v in zip(names, values)}


def _callbacks(app: Dash, session: Session) -> None:
    values_in = (Input({"type": "value", "name": ALL}, "value"), State({"type": "value", "name": ALL}, "id"))
    values_state = (State({"type": "value", "name": ALL}, "value"), State({"type": "value", "name": ALL}, "id"))

    @app.callback(Output("controls", "children"), Output("diagram", "figure"), Input("experiment", "value"),
                  Input("published", "n_clicks"))
    def controls(name: str, _: object) -> tuple[list, dict]:
        experiment = session.experiment(name)
        parameters = session.parameters(experiment)
        groups = []
        for group, names in CONTROLS.items():
            shown = [parameters[n] for n in names if n in parameters and not (n == VEHICLE and experiment.system)]
            if shown:
                groups.append(html.Fieldset([html.Legend(group), *(_control(p, session, experiment)
                                                                   for p in shown)]))
        structure, _ = session.structure(experiment)
        connections = [(*c.start, *c.end) for c in structure.connections]
        return groups, plots.diagram(connections, list(structure.components))

    app.clientside_callback(_SYNC, Output({"type": "value", "name": MATCH}, "value"),
                            Output({"type": "slider", "name": MATCH}, "value"),
                            Input({"type": "slider", "name": MATCH}, "value"),
                            Input({"type": "value", "name": MATCH}, "value"), prevent_initial_call=True)

    @app.callback(Output("run", "data"), Output("label", "data"), Output("metrics", "children"),
                  Output("message", "children"), Output("message", "className"), Output("command", "children"),
                  *values_in, State("experiment", "value"))
    def run(values: list, names: list[dict], name: str) -> tuple:
        if not names:
            return (no_update,) * 6
        started = time.perf_counter()
        outcome = session.run(name, _values(names, values))
        seconds = time.perf_counter() - started
        result = outcome.result
        figure = plots.run_figure(result, f"{name}: {outcome.label}") if result is not None and len(result) > 1 \
            else no_update
        rows = [] if result is None else [html.Tr([html.Th("metric"), html.Th("value")])] + [
            html.Tr([html.Td(metric), html.Td(value, **{"data-metric": metric})])
            for metric, value in plots.metric_rows(result, metrics.METRICS, metrics.METRIC_UNITS)]
        if outcome.message:  # a run that failed says which run; a value refused before any run, which value
            told = f"{name}, {outcome.label}: {outcome.message}" if outcome.command else outcome.message
            return figure, outcome.label, rows, told, "message refused", outcome.command
        told = f"{name}, {outcome.label}: {len(result)} points, run in {seconds:.2f} s"
        return figure, outcome.label, rows, told, "message ok", outcome.command

    app.clientside_callback(_COMPOSE, Output("graph", "figure"), Input("run", "data"), Input("pinned", "data"))
    app.clientside_callback(_PIN, Output("pinned", "data"), Input("pin", "n_clicks"), Input("clear", "n_clicks"),
                            State("run", "data"), State("label", "data"), State("pinned", "data"),
                            prevent_initial_call=True)

    @app.callback(Output("ssv-file", "data"), Input("download-ssv", "n_clicks"), *values_state,
                  State("experiment", "value"), prevent_initial_call=True)
    def download_ssv(_: object, values: list, names: list[dict], name: str) -> dict:
        with tempfile.TemporaryDirectory() as folder:
            path = session.ssv(name, _values(names, values), Path(folder) / f"{Path(name).stem}-app.ssv")
            return dcc.send_bytes(path.read_bytes(), path.name)

    @app.callback(Output("csv-file", "data"), Input("download-csv", "n_clicks"), *values_state,
                  State("experiment", "value"), prevent_initial_call=True)
    def download_csv(_: object, values: list, names: list[dict], name: str) -> dict:
        outcome = session.run(name, _values(names, values))
        if outcome.result is None:
            return no_update
        with tempfile.TemporaryDirectory() as folder:
            path = outcome.result.write(Path(folder) / f"{Path(name).stem}-app.csv")
            return dcc.send_bytes(path.read_bytes(), path.name)

    @app.callback(Output("block", "children"), Input("diagram", "clickData"), *values_state,
                  State("experiment", "value"), prevent_initial_call=True)
    def block(click: dict | None, values: list, names: list[dict], name: str) -> list:
        if not click:
            return no_update
        component = click["points"][0]["customdata"]
        experiment = session.experiment(name)
        described = session.components(experiment)[component]
        now = session.current_values(experiment, _values(names, values))
        rows = [html.Tr([html.Th(h) for h in ("parameter", "value", "unit", "range", "description")])]
        outputs = []
        for v in described["variables"]:
            if v["causality"] == "output":
                outputs.append(f"{component}.{v['name']}")
            if v["causality"] != "parameter":
                continue
            rows.append(html.Tr([html.Td(v["name"]), html.Td(repr(now.get(f"{component}.{v['name']}", v["start"]))),
                                 html.Td(v["unit"] or ""), html.Td(_range(v["min"], v["max"])),
                                 html.Td(v["description"] or "")]))
        return [html.H3(f"{component} ({described['model']}): {described['description'] or ''}"),
                html.Table(rows, className="parameters"),
                html.P("Plot its signals:"),
                dcc.Checklist(id="block-signals", options=outputs, value=[], inline=True),
                dcc.Graph(id="signals", figure={"data": [], "layout": {"height": 60}})]

    @app.callback(Output("signals", "figure"), Input("block-signals", "value"), *values_state,
                  State("experiment", "value"), prevent_initial_call=True)
    def signals(chosen: list[str], values: list, names: list[dict], name: str) -> dict:
        result = session.run(name, _values(names, values)).result
        if not chosen or result is None:
            return {"data": [], "layout": {"height": 60}}
        return plots.signals_figure(result, [n for n in chosen if n in result.names])


def _range(low: float | None, high: float | None) -> str:
    """A declared range as text: "[0, 2]", "≥ 0", "≤ 1" or nothing."""
    if low is not None and high is not None:
        return f"[{low:g}, {high:g}]"
    return f"≥ {low:g}" if low is not None else f"≤ {high:g}" if high is not None else ""


def _control(p: Parameter, session: Session, experiment: Experiment) -> html.Div:
    """A parameter's control: a switch, a choice, or a slider beside a number, with its unit, range and
    description."""
    label = html.Label(f"{p.name}" + (f" [{p.unit}]" if p.unit else ""), title=p.description)
    value_id = {"type": "value", "name": p.name}
    if p.type == "Boolean":
        field = dcc.Checklist(id=value_id, options=[{"label": " on", "value": "on"}],
                              value=["on"] if p.published else [])
        return html.Div([label, field, html.Small(p.description)], className="parameter")
    if p.name == VEHICLE:
        field = dcc.RadioItems(id=value_id, options=list(PLANTS), value=p.published, inline=True)
        return html.Div([label, field, html.Small(p.description)], className="parameter")
    if p.type == "Integer" and p.min is not None and p.max is not None and p.max - p.min <= 5:
        field = dcc.RadioItems(id=value_id, options=list(range(int(p.min), int(p.max) + 1)), value=p.published,
                               inline=True)
        return html.Div([label, field, html.Small(p.description)], className="parameter")
    if p.type == "Integer":
        field = dcc.Input(id=value_id, type="number", value=p.published, step=1, debounce=True)
        return html.Div([label, field, html.Small(p.description)], className="parameter")
    low, high = _span(p, session, experiment)
    slider = dcc.Slider(id={"type": "slider", "name": p.name}, min=low, max=high, step=(high - low) / 200,
                        value=min(max(p.published, low), high), marks=None, updatemode="mouseup",
                        allow_direct_input=False)
    field = dcc.Input(id=value_id, type="number", value=p.published, step="any", debounce=True)
    declared = _range(p.min, p.max)
    return html.Div([label, html.Div([slider, field], className="slider"),
                     html.Small(p.description + (f" (declared {declared})" if declared else ""))],
                    className="parameter")


def _span(p: Parameter, session: Session, experiment: Experiment) -> tuple[float, float]:
    """A slider's span: the declared range, else `SPANS`, else from 0 (or the declared minimum) to twice the
    published value; a push's window spans the run."""
    if p.name in ("human.t_start", "human.t_end"):
        _, pset = session.structure(experiment)
        return 0.0, float(pset.stop_time if pset and pset.stop_time else max(1.0, 2 * p.published))
    for prefix, span in SPANS.items():
        if p.name.startswith(prefix):
            return span
    low = p.min if p.min is not None else min(0.0, 2 * p.published)
    high = p.max if p.max is not None else max(low + 1.0, 2 * abs(p.published))
    return float(low), float(high)
