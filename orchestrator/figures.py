"""Figures in the style of the report's Figs. 3-8, and the summary of a run."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..atomic import replacing  # noqa: E402
from ..fmus import model  # noqa: E402
from . import metrics  # noqa: E402
from .result import Result  # noqa: E402

#: Marks the end of a curve, so that one that stays at a point (a fixed reference) still shows.
_END = {"marker": "o", "markevery": [-1], "markersize": 4}


def altitude(result: Result, component: str = "plant", variable: str = "z") -> np.ndarray:
    """−z: the altitude, as the figures draw it (z points down)."""
    return -result[f"{component}.{variable}"]


def path_figure(result: Result, title: str, out: Path) -> Path:
    """A 3-D path of the vehicle against its reference (Figs. 3 and 4), with x, y and altitude against time."""
    fig = plt.figure(figsize=(13, 6))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.plot(result["admittance.xr"], result["admittance.yr"], altitude(result, "admittance", "zr"), "--",
            label="reference X_r", **_END)
    ax.plot(result["plant.x"], result["plant.y"], altitude(result), label="vehicle", **_END)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("altitude −z [m]")
    ax.legend(fontsize=8)
    histories = [fig.add_subplot(3, 2, 2 * row + 2) for row in range(3)]
    for ax, (label, reference, vehicle) in zip(histories, (
            ("x [m]", result["admittance.xr"], result["plant.x"]),
            ("y [m]", result["admittance.yr"], result["plant.y"]),
            ("altitude −z [m]", altitude(result, "admittance", "zr"), altitude(result)))):
        ax.plot(result.time, reference, "--", label="reference")
        ax.plot(result.time, vehicle, label="vehicle")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    histories[0].legend(fontsize=8)
    histories[-1].set_xlabel("t [s]")
    fig.suptitle(title, fontsize=10)
    return _save(fig, out, caption="The vehicle's path against the reference X_r it is given; altitude is −z "
                                   "(z points down). Right: the same against time, for settling and overshoot.")


def interaction_figure(result: Result, title: str, out: Path) -> Path:
    """x and y against their references, and the estimated force (Figs. 6-8)."""
    t = result.time
    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    for ax, axis in zip(axes[0], "xy"):
        ax.plot(t, result[f"trajectory.{axis}d"], ":", color="gray", label=f"{axis}_d desired", **_END)
        ax.plot(t, result[f"admittance.{axis}r"], "--", label=f"{axis}_r reference", **_END)
        ax.plot(t, result[f"plant.{axis}"], label=f"{axis} vehicle")
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"{axis} [m]")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    ax = axes[1, 0]
    for axis in "xy":
        ax.plot(t, result[f"human.F{axis}"], ":", label=f"F{axis} push")
        ax.plot(t, result[f"estimator.F{axis}"], label=f"F{axis} estimated")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("force [N]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax = axes[1, 1]
    ax.plot(result["trajectory.xd"], result["trajectory.yd"], ":", color="gray", label="desired", **_END)
    ax.plot(result["admittance.xr"], result["admittance.yr"], "--", label="reference", **_END)
    ax.plot(result["plant.x"], result["plant.y"], label="vehicle", **_END)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    # fixed margins: tight_layout would cost a third of the drawing time of these long lines
    fig.subplots_adjust(left=0.07, right=0.985, bottom=0.11, top=0.93, wspace=0.2, hspace=0.28)
    return _save(fig, out, tight=False,
                 caption="Top: x and y of the vehicle, its reference X_r and the desired X_d. Bottom left: the "
                         "human's push F and the filter's estimate. Bottom right: the path in the x-y plane.")


def poles_figure(estimator_parameters: Mapping[str, float], out: Path) -> Path:
    """The Kalman filter's poles in the complex plane (Fig. 5)."""
    poles = estimator_poles(estimator_parameters)
    distinct, counts = _multiplicities(poles)
    fig, (whole, near) = plt.subplots(1, 2, figsize=(11, 4.8))
    for ax in (whole, near):
        ax.plot(distinct.real, distinct.imag, "x", markersize=8)
        for pole, count in zip(distinct, counts):
            if count > 1:  # coincident poles would hide each other
                ax.annotate(f"×{count}", (pole.real, pole.imag), textcoords="offset points", xytext=(5, 5),
                            fontsize=8, annotation_clip=True)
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
    return _save(fig, out, caption="×n marks n coincident poles. Right: the poles with |s| < 20 1/s, enlarged.")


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


def _save(fig: plt.Figure, out: Path, caption: str, tight: bool = True) -> Path:
    """Write ``fig`` with ``caption`` under it (whole or not at all), and close it."""
    try:
        if tight:
            fig.tight_layout(rect=(0, 0.06, 1, 1))
        fig.text(0.5, 0.012, caption, ha="center", va="bottom", fontsize=8, wrap=True)
        if PER_PIXEL:
            for ax in fig.axes:
                _thin_lines(ax, ax.bbox.width * DPI / fig.dpi, ax.bbox.height * DPI / fig.dpi)
        with replacing(out) as temporary:
            fig.savefig(temporary, dpi=DPI)
    finally:
        plt.close(fig)
    return out


def _thin_lines(ax: plt.Axes, width: float, height: float) -> None:
    """Keep of each line of ``ax`` (``width`` × ``height`` pixels) only the points its pixels need.

    A line against a rising x (time) keeps, in each pixel column, its first, last, lowest and
    highest points, so every peak and every vertical stroke stays; any other line (a path in
    the plane or in 3-D) keeps a point after each half pixel of its travel, and its last point.
    """
    if ax.name == "3d":
        x0, x1, y0, y1, z0, z1 = ax.get_w_lims()
        scale = np.array([(x1 - x0), (y1 - y0), (z1 - z0)]) / max(width, height)
    else:
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        scale = np.array([(x1 - x0) / width, (y1 - y0) / height])
    for line in ax.get_lines():
        points = np.column_stack(line.get_data_3d() if ax.name == "3d" else line.get_data()).astype(float)
        if len(points) <= 4 * width or not np.isfinite(points).all() or not np.all(scale > 0):
            continue
        if ax.name != "3d" and np.all(np.diff(points[:, 0]) > 0):
            keep = _per_column(np.floor((points[:, 0] - x0) / scale[0]).astype(np.int64), points[:, 1])
        else:
            travel = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0) / scale, axis=1))])
            keep = np.union1d(np.unique(np.floor(2 * travel), return_index=True)[1], [len(points) - 1])
        if ax.name == "3d":
            line.set_data_3d(*points[keep].T)
        else:
            line.set_data(*points[keep].T)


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
                   "at t [s]", "push to switch-on [s]")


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


CIRCLE_COLUMNS = ("admittance", "|X_r| / radius before the push", "X_r lags X_d by [deg]",
                  "peak distance X - X_d after the push starts [m]", "final distance [m]")


def circle_summary(form: str, result: Result, push_start: float | None) -> tuple[str, ...]:
    """What a form of the admittance does to a circle: the reference's amplitude and lag before the push,
    and the vehicle's distance from X_d after it.

    "Before the push" is its last 10 s, past the reference's start-up transient; the amplitude is the
    mean distance of X_r from the circle's centre over the radius, the lag the mean angle from X_r to X_d.
    """
    t = result.time
    start = push_start if push_start is not None else t[-1]
    before, after = (t >= start - 10.0) & (t < start), t >= start
    xd, yd = result["trajectory.xd"], result["trajectory.yd"]
    cx, cy = xd[before].mean(), yd[before].mean()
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
    return ("experiment", "max |dx| [m]", "max |dy| [m]", "max |dz| [m]",
            f"peak tilt, {first} [deg]", f"peak tilt, {second} [deg]", f"{second} run")


def compare_vehicles(name: str, runs: Mapping[str, Result], stopped: str | None = None) -> tuple[str, ...]:
    """One row of `vehicle_columns`: how far apart two runs of an experiment are, and their peak tilts.

    ``stopped`` is why the second run ended early, if it did; the differences cover the points both have.
    """
    first, second = runs.values()
    n = min(len(first.time), len(second.time))
    differences = [np.abs(first[f"plant.{axis}"][:n] - second[f"plant.{axis}"][:n]).max() for axis in "xyz"]
    return (name, *(f"{d:.2e}" for d in differences), *(f"{tilt(r).max():.2f}" for r in (first, second)),
            stopped or "complete")


def forms_figure(forms: Mapping[str, Result], out: Path) -> Path:
    """Fig. 8 side by side for each form of the admittance: the x-y paths and x(t)."""
    fig, axes = plt.subplots(2, len(forms), figsize=(5.5 * len(forms), 8), squeeze=False)
    for column, (form, result) in enumerate(forms.items()):
        path, history = axes[0, column], axes[1, column]
        path.plot(result["trajectory.xd"], result["trajectory.yd"], ":", color="gray", label="X_d desired", **_END)
        path.plot(result["admittance.xr"], result["admittance.yr"], "--", label="X_r reference", **_END)
        path.plot(result["plant.x"], result["plant.y"], label="vehicle", **_END)
        path.set_aspect("equal", adjustable="datalim")
        path.set_xlabel("x [m]")
        path.set_ylabel("y [m]")
        path.set_title(form, fontsize=9)
        history.plot(result.time, result["trajectory.xd"], ":", color="gray", label="x_d")
        history.plot(result.time, result["admittance.xr"], "--", label="x_r")
        history.plot(result.time, result["plant.x"], label="x")
        history.set_xlabel("t [s]")
        history.set_ylabel("x [m]")
        for ax in (path, history):
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
    fig.suptitle("Fig. 8 with each form of the admittance", fontsize=10)
    return _save(fig, out, caption="Left: eq. (16) as published, X_d entering through the spring only. Right: "
                                   "eq. (15), tracking X_d's motion. Top: x-y paths; bottom: x against time.")


def vehicles_figure(runs: Mapping[str, Result], title: str, out: Path) -> Path:
    """One experiment with each vehicle overlaid: x, y and the tilt against time."""
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    for (vehicle, result), style in zip(runs.items(), ("-", "--")):
        for ax, axis in zip(axes[:2], "xy"):
            ax.plot(result.time, result[f"plant.{axis}"], style, label=f"{vehicle} vehicle")
            ax.set_ylabel(f"{axis} [m]")
        axes[2].plot(result.time, tilt(result), style, label=f"{vehicle} vehicle")
    axes[2].set_ylabel("tilt [deg]")
    for ax in axes:
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    return _save(fig, out, caption="The same experiment with the linear near-hover vehicle and the nonlinear rigid "
                                   "body; the tilt is the angle of the thrust axis from the vertical.")


def format_table(columns: tuple[str, ...], rows: list[tuple[str, ...]]) -> str:
    """A plain-text table with a header of ``columns``."""
    widths = [max(len(r[i]) for r in [columns, *rows]) for i in range(len(columns))]
    line = lambda r: "  ".join(c.ljust(w) for c, w in zip(r, widths))
    return "\n".join([line(columns), "  ".join("-" * w for w in widths), *map(line, rows)])


def sweep_figure(frame: object, varied: list[str], metrics: list[str], with_seeds: bool, out: Path) -> Path | None:
    """A sweep's metrics: against one varied parameter (a band over the seeds), as a heatmap over two
    (the mean over the seeds), or as a histogram over the seeds alone.  None for more than two parameters,
    which no single figure shows."""
    ok = frame[frame["status"] == "ok"]
    if len(varied) > 2 or (not varied and not with_seeds) or not metrics:
        return None
    columns = min(4, len(metrics))
    rows = -(-len(metrics) // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(4.2 * columns, 3.4 * rows + 0.4), squeeze=False)
    for ax in axes.flat[len(metrics):]:
        ax.set_visible(False)
    for ax, metric in zip(axes.flat, metrics):
        if not varied:
            ax.hist(ok[metric].dropna(), bins=max(5, min(30, len(ok) // 3)))
            ax.set_xlabel(metric)
            ax.set_ylabel("runs")
        elif len(varied) == 1:
            by = ok.groupby(varied[0])[metric]
            mean, low, high = by.mean(), by.min(), by.max()
            ax.plot(mean.index, mean.values, "o-", label="mean over the seeds" if with_seeds else None)
            if with_seeds:
                ax.fill_between(mean.index, low.values, high.values, alpha=0.25, label="min to max")
                ax.legend(fontsize=7)
            ax.set_xlabel(varied[0])
            ax.set_ylabel(metric)
            ax.grid(alpha=0.3)
        else:
            table = ok.pivot_table(index=varied[1], columns=varied[0], values=metric, aggfunc="mean").reindex(
                index=sorted(frame[varied[1]].unique()), columns=sorted(frame[varied[0]].unique()))
            image = ax.imshow(table.values, origin="lower", aspect="auto",
                              extent=(-0.5, table.shape[1] - 0.5, -0.5, table.shape[0] - 0.5))
            ax.set_xticks(range(table.shape[1]), [f"{v:g}" for v in table.columns], fontsize=7)
            ax.set_yticks(range(table.shape[0]), [f"{v:g}" for v in table.index], fontsize=7)
            ax.set_xlabel(varied[0])
            ax.set_ylabel(varied[1])
            ax.set_title(metric, fontsize=9)
            fig.colorbar(image, ax=ax)
    failed = len(frame) - len(ok)
    caption = (f"{len(frame)} runs" + (f", of which {failed} diverged or failed and are left out" if failed else "")
               + (": the band spans the noise seeds" if with_seeds and len(varied) == 1 else ""))
    return _save(fig, out, caption=caption)
