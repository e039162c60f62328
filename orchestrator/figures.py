"""Figures in the style of the report's Figs. 3-8, and the summary of a run."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from fmus import model  # noqa: E402
from orchestrator.result import Result  # noqa: E402


def path_figure(result: Result, title: str, out: Path) -> Path:
    """A 3-D path of the vehicle against its reference (Figs. 3 and 4)."""
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot(result["admittance.xr"], result["admittance.yr"], result["admittance.zr"], "--", label="reference")
    ax.plot(result["plant.x"], result["plant.y"], result["plant.z"], label="vehicle")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(title, fontsize=9)
    ax.legend()
    return _save(fig, out)


def interaction_figure(result: Result, title: str, out: Path) -> Path:
    """x and y against their references, and the estimated force (Figs. 6-8)."""
    t = result.time
    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    for ax, axis in zip(axes[0], "xy"):
        ax.plot(t, result[f"trajectory.{axis}d"], ":", color="gray", label=f"{axis}_d desired")
        ax.plot(t, result[f"admittance.{axis}r"], "--", label=f"{axis}_r reference")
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
    ax.plot(result["trajectory.xd"], result["trajectory.yd"], ":", color="gray", label="desired")
    ax.plot(result["admittance.xr"], result["admittance.yr"], "--", label="reference")
    ax.plot(result["plant.x"], result["plant.y"], label="vehicle")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    # fixed margins: tight_layout would cost a third of the drawing time of these long lines
    fig.subplots_adjust(left=0.07, right=0.985, bottom=0.075, top=0.93, wspace=0.2, hspace=0.28)
    return _save(fig, out, tight=False)


def poles_figure(estimator_parameters: Mapping[str, float], out: Path) -> Path:
    """The Kalman filter's poles in the complex plane (Fig. 5)."""
    poles = estimator_poles(estimator_parameters)
    fig, (whole, near) = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax in (whole, near):
        ax.plot(poles.real, poles.imag, "x", markersize=8)
        ax.axvline(0, color="black", linewidth=0.8)
        ax.set_xlabel("real [1/s]")
        ax.set_ylabel("imaginary [1/s]")
        ax.grid(alpha=0.3)
    whole.set_title("All 18 poles of the force-augmented Kalman filter", fontsize=9)
    slow = poles[np.abs(poles) < 20]
    near.set_xlim(min(-1.0, 1.2 * slow.real.min()), 0.2)
    near.set_ylim(-1.2 * max(1.0, np.abs(slow.imag).max()), 1.2 * max(1.0, np.abs(slow.imag).max()))
    near.set_title("The slow poles, |s| < 20 1/s", fontsize=9)
    return _save(fig, out)


def estimator_poles(p: Mapping[str, float]) -> np.ndarray:
    """eig(Ak − L Ck) of eq. (23), for the estimator's parameters."""
    filter_ = model.kalman_filter(*(p[n] for n in model.VEHICLE_PARAMETERS + model.COVARIANCE_PARAMETERS))
    return np.linalg.eigvals(filter_.A)


def _save(fig: plt.Figure, out: Path, tight: bool = True) -> Path:
    out.parent.mkdir(parents=True, exist_ok=True)
    if tight:
        fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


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
        applied = np.column_stack([result[f"admittance.F{a}_applied"] for a in "xyz"])
        on = np.flatnonzero((np.abs(applied).max(axis=1) > 0) & (t >= push_start))
        delay = f"{t[on[0]] - push_start:.3f}" if on.size else "never"
    return (name, final, f"({peak_x:.2f}, {peak_y:.2f})", f"{force[k]:.2f}", f"{t[k]:.2f}", delay)


def format_table(rows: list[tuple[str, ...]]) -> str:
    """A plain-text table with `SUMMARY_COLUMNS`."""
    widths = [max(len(r[i]) for r in [SUMMARY_COLUMNS, *rows]) for i in range(len(SUMMARY_COLUMNS))]
    line = lambda r: "  ".join(c.ljust(w) for c, w in zip(r, widths))
    return "\n".join([line(SUMMARY_COLUMNS), "  ".join("-" * w for w in widths), *map(line, rows)])
