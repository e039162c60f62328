"""Figures in the style of the report's Figs. 3-8, and the summary of a run.

Each is a `matplotlib.figure.Figure` on an Agg canvas (`new_figure`): no ``matplotlib.pyplot``, whose import
and global figure manager a figure written once to a file needs neither of.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator, ScalarFormatter

from ..atomic import replacing
from ..fmus import model
from . import metrics
from .engine.result import Result

#: Marks the end of a curve, so that one that stays at a point (a fixed reference) still shows.
_END = {"marker": "o", "markevery": [-1], "markersize": 4}


def new_figure(width: float, height: float) -> Figure:
    """A figure of ``width`` × ``height`` inches on its own Agg canvas, which lays it out and writes its PNG."""
    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    return fig


def legend_above(ax: Axes, ncols: int | None = None) -> None:
    """``ax``'s legend in a row (``ncols`` entries to a row) just above it, outside the data, so that it hides
    no curve."""
    labels = ax.get_legend_handles_labels()[1]
    ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncols=ncols or len(labels), fontsize=8, frameon=False,
              borderaxespad=0.2, handlelength=2.5, columnspacing=1.2)


def altitude(result: Result, component: str = "plant", variable: str = "z") -> np.ndarray:
    """−z: the altitude, as the figures draw it (z points down)."""
    return -result[f"{component}.{variable}"]


def path_figure(result: Result, title: str, out: Path) -> Path:
    """A 3-D path of the vehicle against its reference (Figs. 3 and 4), with x, y and altitude against time."""
    fig = new_figure(13, 6)
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    path = np.column_stack([result["plant.x"], result["plant.y"], altitude(result)])
    reference = np.column_stack([result["admittance.xr"], result["admittance.yr"],
                                 altitude(result, "admittance", "zr")])
    ax.plot(*reference.T, "--", label="reference X_r")
    ax.plot(*path.T, label="vehicle")
    # hollow and larger, so that a vehicle that reaches a fixed reference does not hide it
    ax.plot(*reference[-1:].T, "o", markersize=11, markerfacecolor="none", color="C0", label="X_r at the end")
    ax.plot(*path[:1].T, "s", color="black", markersize=5, label="start")
    ax.plot(*path[-1:].T, "o", color="C1", markersize=5, label="vehicle at the end")
    ranges = np.ptp(np.vstack([path, reference]), axis=0)
    # each axis to scale, but none thinner than half the longest, so a 10 m drop reads as one
    ax.set_box_aspect(np.maximum(ranges, ranges.max() / 2) if ranges.max() > 0 else None)
    ax.view_init(elev=20, azim=-35)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(4))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("altitude −z [m]", labelpad=10)
    legend_above(ax, ncols=3)
    histories = [fig.add_subplot(3, 2, 2 * row + 2) for row in range(3)]
    for ax, label, column in zip(histories, ("x [m]", "y [m]", "altitude −z [m]"), range(3)):
        ax.plot(result.time, reference[:, column], "--", label="reference")
        ax.plot(result.time, path[:, column], label="vehicle")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    legend_above(histories[0])
    histories[-1].set_xlabel("t [s]")
    fig.suptitle(title, fontsize=10)
    moving = np.ptp(reference[len(reference) // 2:], axis=0).max() > 1e-6  # in the second half of the run
    told = ("The vehicle's path along the moving reference X_r it is given" if moving else
            "The vehicle's path to the fixed reference X_r it is given")
    return _save(fig, out, caption=f"{told}. z points down: the altitude drawn is −z, so z = 10 m is 10 m below the "
                                   "start. Right: the same against time, "
                                   + ("for the lag behind X_r." if moving else "for settling and overshoot."))


def interaction_figure(result: Result, title: str, out: Path) -> Path:
    """x and y against their references, and the estimated force (Figs. 6-8)."""
    t = result.time
    fig = new_figure(11, 7)
    axes = fig.subplots(2, 2)
    for ax, axis in zip(axes[0], "xy"):
        ax.plot(t, result[f"trajectory.{axis}d"], ":", color="gray", label=f"{axis}_d desired", **_END)
        ax.plot(t, result[f"admittance.{axis}r"], "--", label=f"{axis}_r reference", **_END)
        ax.plot(t, result[f"plant.{axis}"], label=f"{axis} vehicle")
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"{axis} [m]")
        legend_above(ax)
        ax.grid(alpha=0.3)
    ax = axes[1, 0]
    for axis, color in zip("xy", ("C2", "C3")):  # each push and its estimate in one colour
        ax.plot(t, result[f"human.F{axis}"], ":", color=color, label=f"F{axis} push")
        ax.plot(t, result[f"estimator.F{axis}"], color=color, label=f"F{axis} estimated")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("force [N]")
    legend_above(ax)
    ax.grid(alpha=0.3)
    ax = axes[1, 1]
    ax.plot(result["trajectory.xd"], result["trajectory.yd"], ":", color="gray", label="desired", **_END)
    ax.plot(result["admittance.xr"], result["admittance.yr"], "--", label="reference", **_END)
    ax.plot(result["plant.x"], result["plant.y"], label="vehicle", **_END)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    legend_above(ax)
    ax.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    # fixed margins: tight_layout would cost a third of the drawing time of these long lines
    top = 0.9 - 0.03 * title.count("\n")  # a changed run's title has a second line
    fig.subplots_adjust(left=0.07, right=0.985, bottom=0.135, top=top, wspace=0.2, hspace=0.42)
    return _save(fig, out, tight=False,
                 caption="Top: x and y of the vehicle, its reference X_r and the desired X_d. Bottom left: the "
                         "human's push F and the filter's estimate. Bottom right: the path in the x-y plane. A dot "
                         "marks where each curve ends, so that a fixed point still shows.")


def signals_figure(result: Result, names: list[str], title: str, out: Path) -> Path:
    """The signals ``names`` of ``result`` against time, a panel per unit in the order the names first use it,
    each labelled with its unit (``quadcosim plot``)."""
    by_unit: dict[str, list[str]] = {}
    for name in names:
        by_unit.setdefault(result.units[name], []).append(name)
    fig = new_figure(9, 1.2 + 2.4 * len(by_unit))
    axes = fig.subplots(len(by_unit), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (unit, names) in zip(axes, by_unit.items()):
        for name in names:
            ax.plot(result.time, result[name], label=name)
        ax.set_ylabel(f"[{unit}]" if unit else "(no unit)")
        legend_above(ax)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title, fontsize=10)
    return _save(fig, out, caption="" if result.complete else f"Incomplete run: {result.error}")


def poles_figure(estimator_parameters: Mapping[str, float], out: Path) -> Path:
    """The Kalman filter's poles in the complex plane (Fig. 5)."""
    poles = estimator_poles(estimator_parameters)
    distinct, counts = _multiplicities(poles)
    fig = new_figure(11, 4.8)
    whole, near = fig.subplots(1, 2)
    slow = np.abs(distinct) < 20
    for ax, labelled in ((whole, ~slow), (near, slow)):  # the slow ones crowd the left panel: labelled right
        ax.plot(distinct.real, distinct.imag, "x", markersize=8)
        repeated = [i for i in np.argsort(distinct.real) if labelled[i] and counts[i] > 1]
        for k, i in enumerate(repeated):  # coincident poles would hide each other; neighbours' labels alternate
            # left of the pole, away from the imaginary axis that the right panel ends on
            ax.annotate(f"×{counts[i]}", (distinct[i].real, distinct[i].imag), textcoords="offset points",
                        xytext=(-5, 6) if k % 2 == 0 else (-5, -14), ha="right", fontsize=8, annotation_clip=True)
        ax.axvline(0, color="black", linewidth=0.8)
        ax.set_xlabel("real [1/s]")
        ax.set_ylabel("imaginary [1/s]")
        ax.grid(alpha=0.3)
    whole.set_title(f"All {len(poles)} poles of the force-augmented Kalman filter", fontsize=9)
    slow = poles[np.abs(poles) < 20]
    near.set_xlim(min(-1.0, 1.2 * slow.real.min()), 0.2)
    near.set_ylim(-1.2 * max(1.0, np.abs(slow.imag).max()), 1.2 * max(1.0, np.abs(slow.imag).max()))
    near.set_title("The slow poles, |s| < 20 1/s", fontsize=9)
    fig.suptitle("Fig. 5: poles of the Kalman filter, eig(A_k − L C_k)", fontsize=10)
    return _save(fig, out, caption="×n marks n coincident poles. Right: the poles with |s| < 20 1/s, enlarged and "
                                   "labelled there.")


def _multiplicities(poles: np.ndarray) -> tuple[np.ndarray, list[int]]:
    """The distinct poles (equal to 1e-6 relative) and how many times each occurs."""
    distinct: list[complex] = []
    counts: list[int] = []
    for pole in poles:
        for i, seen in enumerate(distinct):
            if abs(pole - seen) <= 1e-6 * max(1.0, abs(seen)):
                counts[i] += 1
                break
        else:
            distinct.append(complex(pole))
            counts.append(1)
    return np.array(distinct), counts


def estimator_poles(p: Mapping[str, float]) -> np.ndarray:
    """eig(Ak − L Ck) of eq. (23), for the estimator's parameters."""
    filter_ = model.kalman_filter(*(p[n] for n in model.VEHICLE_PARAMETERS + model.COVARIANCE_PARAMETERS))
    return np.linalg.eigvals(filter_.A)


#: The resolution the figures are written at.
DPI = 110
#: Whether `_save` draws each line with only the points its pixels need (off: every point, for comparison).
PER_PIXEL = True


def _save(fig: Figure, out: Path, caption: str, tight: bool = True) -> Path:
    """Write ``fig`` with ``caption`` under it (whole or not at all)."""
    if tight:
        fig.tight_layout(rect=(0, 0.06, 1, 1))
    fig.text(0.5, 0.012, caption, ha="center", va="bottom", fontsize=8, wrap=True)
    if PER_PIXEL:
        for ax in fig.axes:
            _thin_lines(ax, ax.bbox.width * DPI / fig.dpi, ax.bbox.height * DPI / fig.dpi)
    with replacing(out) as temporary:
        fig.savefig(temporary, dpi=DPI)
    return out


def _thin_lines(ax: Axes, width: float, height: float) -> None:
    """Keep of each line of ``ax`` (``width`` × ``height`` pixels) only the points its pixels need
    (`kept_points`)."""
    if ax.name == "3d":
        x0, x1, y0, y1, z0, z1 = ax.get_w_lims()
        scale = np.array([(x1 - x0), (y1 - y0), (z1 - z0)]) / max(width, height)
    else:
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        scale = np.array([(x1 - x0) / width, (y1 - y0) / height])
    for line in ax.get_lines():
        points = np.column_stack(line.get_data_3d() if ax.name == "3d" else line.get_data()).astype(float)
        if len(points) <= 4 * width:
            continue
        keep = kept_points(points, scale, x0, by_column=ax.name != "3d")
        if ax.name == "3d":
            line.set_data_3d(*points[keep].T)
        else:
            line.set_data(*points[keep].T)


def kept_points(points: np.ndarray, scale: np.ndarray, x0: float, by_column: bool = True) -> np.ndarray:
    """The indices of the points of a line (rows of ``points``) that a drawing of ``scale`` data units a pixel
    (per axis), whose first column starts at ``x0``, needs.

    A line against a rising x (time; ``by_column``) keeps, in each pixel column, its first, last, lowest
    and highest points, so every peak and every vertical stroke stays; any other line (a path in the
    plane or in 3-D) keeps a point after each half pixel of its travel, and its last point.  A line
    with a value not finite, or a scale of zero, keeps every point.
    """
    if not np.isfinite(points).all() or not np.all(scale > 0):
        return np.arange(len(points))
    if by_column and np.all(np.diff(points[:, 0]) > 0):
        return _per_column(np.floor((points[:, 0] - x0) / scale[0]).astype(np.int64), points[:, 1])
    travel = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0) / scale, axis=1))])
    return np.union1d(np.unique(np.floor(2 * travel), return_index=True)[1], [len(points) - 1])


def _per_column(column: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The indices of the first, last, lowest and highest point of each run of equal ``column`` values."""
    starts = np.flatnonzero(np.diff(column, prepend=column[0] - 1))
    ends = np.append(starts[1:], len(y)) - 1
    group = np.repeat(np.arange(len(starts)), np.diff(np.append(starts, len(y))))
    by_value = np.lexsort((y, group))  # sorted by group, then by y
    first_in_group = np.searchsorted(group[by_value], np.arange(len(starts)))
    lowest = by_value[first_in_group]
    highest = by_value[np.append(first_in_group[1:], len(y)) - 1]
    return np.unique(np.concatenate([starts, ends, lowest, highest]))


SUMMARY_COLUMNS = ("experiment", "final x, y, z [m]", "peak x, y [m]", "peak |F_hat| [N]",
                   "at t [s]", "push to switch [s]")


def summarize(name: str, result: Result, push_start: float | None) -> tuple[str, ...]:
    """One row of the summary table for a run."""
    t = result.time
    x, y, z = result["plant.x"], result["plant.y"], result["plant.z"]
    final = f"({x[-1]:.2f}, {y[-1]:.2f}, {z[-1]:.2f})"
    peak_x, peak_y = x[np.argmax(np.abs(x))], y[np.argmax(np.abs(y))]
    force = np.linalg.norm(np.column_stack([result[f"estimator.F{a}"] for a in "xyz"]), axis=1)
    k = int(np.argmax(force))
    delay = "-"
    if push_start is not None:
        seconds = metrics.switch_delay(result)
        delay = "never" if np.isnan(seconds) else f"{seconds:.3f}"
    return (name, final, f"({peak_x:.2f}, {peak_y:.2f})", f"{force[k]:.2f}", f"{t[k]:.2f}", delay)


CIRCLE_COLUMNS = ("admittance", "|X_r| / R", "X_r lags X_d [deg]", "peak |X - X_d| [m]", "final |X - X_d| [m]")
#: What `CIRCLE_COLUMNS` measure, printed under their table.
CIRCLE_NOTE = ("|X_r| / R and the lag: over the 10 s before the push, X_r's mean distance from the\n"
               "circle's centre over the radius R, and its mean angle behind X_d. Peak |X - X_d|: the\n"
               "vehicle's largest distance from X_d from the push on.")


def circle_summary(form: str, result: Result, push_start: float | None) -> tuple[str, ...]:
    """What a form of the admittance does to a circle: the reference's amplitude and lag before the push,
    and the vehicle's distance from X_d after it.

    "Before the push" is its last 10 s, mostly past the reference's start-up transient; the amplitude is
    the mean distance of X_r from the circle's centre over the radius, the lag the mean angle from X_r to X_d.
    The circle is fitted to X_d's points in that window (least squares, the centre c and r² − |c|² linear
    in |X_d|² = 2 c·X_d + r² − |c|²), since a mean of X_d is off the centre unless the window holds whole turns.
    """
    t = result.time
    start = push_start if push_start is not None else t[-1]
    before, after = (t >= start - 10.0) & (t < start), t >= start
    xd, yd = result["trajectory.xd"], result["trajectory.yd"]
    design = np.column_stack([2 * xd[before], 2 * yd[before], np.ones(before.sum())])
    (cx, cy, _), *_ = np.linalg.lstsq(design, xd[before] ** 2 + yd[before] ** 2, rcond=None)
    radius = np.hypot(xd - cx, yd - cy)[before].mean()
    reference = (result["admittance.xr"] - cx) + 1j * (result["admittance.yr"] - cy)
    desired = (xd - cx) + 1j * (yd - cy)
    ratio = np.abs(reference[before]).mean() / radius
    lag = np.degrees(np.angle(desired[before] / reference[before]).mean())
    distance = np.hypot(result["plant.x"] - xd, result["plant.y"] - yd)
    return (form, f"{ratio:.3f}", f"{lag:.1f}", f"{distance[after].max():.2f}", f"{distance[-1]:.3f}")


def tilt(result: Result) -> np.ndarray:
    """The angle between the body's z axis and the vertical, arccos(cos φ cos θ), in degrees."""
    return np.degrees(np.arccos(np.clip(np.cos(result["plant.phi"]) * np.cos(result["plant.theta"]), -1, 1)))


def vehicle_columns(first: str, second: str) -> tuple[str, ...]:
    return ("experiment", "|dx| [m]", "|dy| [m]", "|dz| [m]", f"tilt {first} [deg]", f"tilt {second} [deg]",
            f"{second} run")


def compare_vehicles(name: str, runs: Mapping[str, Result]) -> tuple[str, ...]:
    """One row of `vehicle_columns`: how far apart two runs of an experiment are, and their peak tilts.

    The differences cover the points both runs have; the last column says where the second one stopped,
    if it stopped early (its reason is ``result.error``).
    """
    first, second = runs.values()
    n = min(len(first.time), len(second.time))
    differences = [np.abs(first[f"plant.{axis}"][:n] - second[f"plant.{axis}"][:n]).max() for axis in "xyz"]
    ended = "complete" if second.complete else f"stopped at {second.time[-1]:.2f} s"
    return (name, *(f"{d:.2e}" for d in differences), *(f"{tilt(r).max():.2f}" for r in (first, second)), ended)


#: X_d drawn wide and light under the others, so that it shows where X_r runs on it.
_UNDER = {"color": "0.6", "linewidth": 4, "alpha": 0.45, "solid_capstyle": "butt"}


def forms_figure(forms: Mapping[str, Result], out: Path) -> Path:
    """Fig. 8 side by side for each form of the admittance: the x-y paths and x(t), the columns on the same
    ranges."""
    fig = new_figure(5.5 * len(forms), 8.4)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.12, top=0.88, wspace=0.2, hspace=0.35)
    axes = fig.subplots(2, len(forms), squeeze=False, sharex="row", sharey="row")
    for column, (form, result) in enumerate(forms.items()):
        path, history = axes[0, column], axes[1, column]
        path.plot(result["trajectory.xd"], result["trajectory.yd"], label="X_d desired", **_UNDER)
        path.plot(result["admittance.xr"], result["admittance.yr"], "--", label="X_r reference", **_END)
        path.plot(result["plant.x"], result["plant.y"], label="vehicle", **_END)
        path.set_aspect("equal", adjustable="box")
        path.set_xlabel("x [m]")
        path.set_ylabel("y [m]")
        history.plot(result.time, result["trajectory.xd"], label="x_d", **_UNDER)
        history.plot(result.time, result["admittance.xr"], "--", label="x_r")
        history.plot(result.time, result["plant.x"], label="x")
        history.set_xlabel("t [s]")
        history.set_ylabel("x [m]")
        for ax in (path, history):
            ax.grid(alpha=0.3)
            legend_above(ax)
        path.set_title(form, fontsize=9, pad=22)  # above the legend
    fig.suptitle("Fig. 8 with each form of the admittance", fontsize=10)
    return _save(fig, out, tight=False,
                 caption="Left: eq. (16) as published, X_d entering through the spring only. Right: "
                         "eq. (15), tracking X_d's motion: X_r runs on X_d (the wide grey line) until the push. "
                         "Top: x-y paths, a dot where each ends; bottom: x against time. Both columns share "
                         "their ranges.")


def vehicles_figure(runs: Mapping[str, Result], title: str, out: Path) -> Path:
    """One experiment with each vehicle: x, y and the tilt against time, overlaid (top), and the second vehicle's
    less the first's (bottom), where the two curves above lie too close to tell apart."""
    fig = new_figure(14, 6.6)
    axes = fig.subplots(2, 3, sharex=True)
    (first, one), (second, other) = runs.items()
    n = min(len(one), len(other))  # the points both have: a run that stopped early has fewer
    signals = {"x [m]": lambda r: r["plant.x"], "y [m]": lambda r: r["plant.y"], "tilt [deg]": tilt}
    for column, (label, signal) in enumerate(signals.items()):
        top, bottom = axes[:, column]
        for (vehicle, result), style in zip(runs.items(), ("-", "--")):
            top.plot(result.time, signal(result), style, label=f"{vehicle} vehicle")
        bottom.plot(one.time[:n], signal(other)[:n] - signal(one)[:n], color="C2", label=f"{second} − {first}")
        top.set_ylabel(label)
        bottom.set_ylabel(f"difference, {label}")
        bottom.set_xlabel("t [s]")
        for ax in (top, bottom):
            ax.grid(alpha=0.3)
            legend_above(ax)
    fig.suptitle(title, fontsize=10)
    return _save(fig, out, caption="The same experiment with the linear near-hover vehicle and the nonlinear rigid "
                                   "body; the tilt is the angle of the thrust axis from the vertical. Bottom: the "
                                   f"{second} vehicle's value less the {first}'s.")


def format_table(columns: tuple[str, ...], rows: list[tuple[str, ...]]) -> str:
    """A plain-text table with a header of ``columns``."""
    widths = [max(len(r[i]) for r in [columns, *rows]) for i in range(len(columns))]
    line = lambda r: "  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip()
    return "\n".join([line(columns), "  ".join("-" * w for w in widths), *map(line, rows)])


def sweep_figure(frame: object, varied: list[str], metrics: list[str], with_seeds: bool, out: Path,
                 units: Mapping[str, str] | None = None) -> Path | None:
    """A sweep's metrics: against one varied parameter (a band over the seeds), as a heatmap over two
    (the mean over the seeds), or as a histogram over the seeds alone.  None for more than two parameters,
    which no single figure shows.  ``units`` gives the unit of a parameter or metric, by its column."""
    ok = frame[frame["status"] == "ok"]
    if len(varied) > 2 or (not varied and not with_seeds) or not metrics:
        return None
    def label(name: str) -> str:  # a metric in words ("peak displacement"), a parameter by its name
        words = name if "." in name else name.replace("_", " ")
        return f"{words} [{units[name]}]" if units and units.get(name) else words

    columns = min(4, len(metrics))
    rows = -(-len(metrics) // columns)
    fig = new_figure(4.2 * columns, 3.4 * rows + 0.6)
    axes = fig.subplots(rows, columns, squeeze=False)
    for ax in axes.flat[len(metrics):]:
        ax.set_visible(False)
    blank = False
    for ax, metric in zip(axes.flat, metrics):
        if not varied:
            values = ok[metric].dropna()
            ax.set_xlabel(label(metric))
            ax.set_ylabel("runs")
            if values.empty:
                ax.text(0.5, 0.5, "no run gave a value", transform=ax.transAxes, ha="center", va="center")
                ax.set_xticks([])
                ax.set_yticks([])
                continue
            ax.hist(values, bins=max(5, min(30, len(ok) // 3)))
            ax.yaxis.set_major_locator(MaxNLocator(integer=True))
            if len(values) < len(ok):
                ax.set_title(f"{len(ok) - len(values)} of {len(ok)} runs without a value", fontsize=8)
        elif len(varied) == 1:
            by = ok.groupby(varied[0])[metric]
            mean, low, high = by.mean(), by.min(), by.max()
            ax.plot(mean.index, mean.values, "o-", label="mean over the seeds" if with_seeds else None)
            if with_seeds:
                ax.fill_between(mean.index, low.values, high.values, alpha=0.25, label="min to max")
                legend_above(ax)
            ax.set_xlabel(label(varied[0]))
            ax.set_ylabel(label(metric))
            ax.yaxis.set_major_formatter(ScalarFormatter(useOffset=False))  # no "+2.497" above the axis
            ax.grid(alpha=0.3)
            missing = int(ok[metric].isna().sum())
            if missing:
                ax.set_title(f"{missing} of {len(ok)} runs without a value, left out of the curve", fontsize=8,
                             pad=18 if with_seeds else None)  # above the legend
        else:
            table = ok.pivot_table(index=varied[1], columns=varied[0], values=metric, aggfunc="mean").reindex(
                index=sorted(frame[varied[1]].unique()), columns=sorted(frame[varied[0]].unique()))
            ax.set_facecolor("none")
            ax.patch.set(hatch="///", edgecolor="0.75")  # shows through the cells without a value
            image = ax.imshow(table.values, origin="lower", aspect="auto",
                              extent=(-0.5, table.shape[1] - 0.5, -0.5, table.shape[0] - 0.5))
            blank |= bool(np.isnan(table.values).any())
            ax.set_xticks(range(table.shape[1]), [f"{v:g}" for v in table.columns], fontsize=7)
            ax.set_yticks(range(table.shape[0]), [f"{v:g}" for v in table.index], fontsize=7)
            ax.set_xlabel(label(varied[0]))
            ax.set_ylabel(label(varied[1]))
            ax.set_title(label(metric), fontsize=9)
            bar = fig.colorbar(image, ax=ax)
            bar.formatter = ScalarFormatter(useOffset=False)  # an offset ("1e-6+2.48") would cover the title
            bar.update_ticks()
            bar.ax.tick_params(labelsize=7)
    failed = len(frame) - len(ok)
    caption = (f"{len(frame)} runs" + (f", of which {failed} diverged or failed and are left out" if failed else "")
               + (": the band spans the noise seeds" if with_seeds and len(varied) == 1 else "")
               + (". Hatched cells: no run there gave a value" if blank else ""))
    return _save(fig, out, caption=caption)
