"""The figures: drawn with only the points their pixels need, and not drawn (nor matplotlib loaded) when not
wanted; the light commands load neither matplotlib nor scipy."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from quadcosim import ssp
from quadcosim.orchestrator import experiments, figures
from quadcosim.orchestrator.experiments import simulate


@pytest.mark.parametrize("experiment", ["fig8-circle-force", "fig4-spiral"])
def test_lines_drawn_per_pixel_look_as_with_every_point(native_archive, tmp_path, monkeypatch, experiment):
    """Against the drawing of every point: the same picture but for anti-aliasing and the phase of dashes,
    within what the eye cannot tell (a mean difference under 0.1 % of full scale, and fewer than 0.5 % of the
    pixels off by more than a tenth)."""
    result = simulate(native_archive, experiment, progress=False)
    images = {}
    for per_pixel in (False, True):
        monkeypatch.setattr(figures, "PER_PIXEL", per_pixel)
        images[per_pixel] = matplotlib.image.imread(experiments.figure(result, experiment,
                                                                       tmp_path / f"{per_pixel}.png"))
    difference = np.abs(images[True] - images[False])
    assert difference.mean() < 1e-3
    assert (difference.max(axis=2) > 0.1).mean() < 5e-3


def test_a_line_against_time_keeps_every_peak_and_its_end(tmp_path):
    import matplotlib.pyplot as plt

    t = np.linspace(0.0, 40.0, 40_001)
    y = np.sin(t) + 0.01 * np.random.default_rng(1).standard_normal(t.size)
    y[12_345] = 3.0  # a one-sample spike
    fig, ax = plt.subplots(figsize=(5, 3))
    line, = ax.plot(t, y)
    figures._thin_lines(ax, 400, 200)
    kept_t, kept_y = line.get_data()
    plt.close(fig)
    assert len(kept_t) <= 4 * 400 + 4
    assert kept_y.max() == 3.0 and kept_y.min() == y.min()
    assert (kept_t[0], kept_t[-1]) == (t[0], t[-1]) and np.all(np.diff(kept_t) > 0)
    # in every pixel column, the line still spans what it spanned
    column = np.floor((t - ax.get_xlim()[0]) / np.ptp(ax.get_xlim()) * 400)
    kept_column = np.floor((kept_t - ax.get_xlim()[0]) / np.ptp(ax.get_xlim()) * 400)
    for c in (50, 200, 350):  # columns the line crosses (the axes have margins)
        np.testing.assert_array_equal([y[column == c].min(), y[column == c].max()],
                                      [kept_y[kept_column == c].min(), kept_y[kept_column == c].max()])


def modules_loaded_by(*arguments: str, cwd: Path, whole_names: bool = False) -> set[str]:
    """The top-level packages (with ``whole_names``, the modules) that ``quadcosim ARGUMENTS`` has imported when
    it ends."""
    name = "m" if whole_names else "m.partition('.')[0]"
    code = ("import sys; from quadcosim.orchestrator.cli import main\n"
            "try:\n    main(sys.argv[1:])\nexcept SystemExit:\n    pass\n"
            f"print(' '.join(sorted({{{name} for m in sys.modules}})), file=sys.stderr)")
    process = subprocess.run([sys.executable, "-c", code, *arguments], cwd=cwd, capture_output=True, text=True,
                             timeout=300)
    return set(process.stderr.splitlines()[-1].split())


@pytest.mark.parametrize("arguments", [["--version"], ["--help"], ["list"]])
def test_the_light_commands_load_neither_numpy_nor_matplotlib_nor_scipy(tmp_path, arguments):
    assert not modules_loaded_by(*arguments, cwd=tmp_path) & {"numpy", "matplotlib", "scipy", "fmpy", "pythonfmu"}


def test_describe_loads_neither_matplotlib_nor_scipy(cache, tmp_path):
    assert not modules_loaded_by("describe", "controller", cwd=tmp_path) & {"matplotlib", "scipy", "sympy"}


def test_a_run_without_its_figure_writes_the_data_alone_and_loads_no_matplotlib(native_archive, tmp_path):
    loaded = modules_loaded_by("run", "fig7-force-k09", "--system", str(native_archive), "--stop-time", "1",
                               "--out", "out", "--no-figure", cwd=tmp_path)
    written = ["fig7-force-k09--stop=1.0,system=quadcopter-native.csv"]
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == written
    assert "matplotlib" not in loaded and "scipy" not in loaded


@pytest.mark.parametrize("command", ["run", "sweep", pytest.param("paper", marks=pytest.mark.slow)])
def test_the_figures_are_drawn_without_pyplot(native_archive, cache, tmp_path, command):
    """Figures of matplotlib.figure.Figure on the Agg canvas: the paper's Fig. 5 and the sweep's figure too."""
    arguments = {"run": ["run", "fig8-circle-force", "--stop-time", "2", "--system", str(native_archive)],
                 "sweep": ["sweep", "fig7-force-k09", "--vary", "admittance.Dx=1,2", "--stop-time", "2",
                           "--system", str(native_archive)],
                 "paper": ["paper", "--native"]}[command]
    loaded = modules_loaded_by(*arguments, "--out", "out", cwd=tmp_path, whole_names=True)
    assert "matplotlib.figure" in loaded and "matplotlib.pyplot" not in loaded
    assert list((tmp_path / "out").rglob("*.png"))


@pytest.fixture
def drawn(monkeypatch):
    """The figures that `figures._save` is given, kept for the test to read instead of written."""
    kept = []
    monkeypatch.setattr(figures, "_save", lambda fig, out, caption, tight=True: kept.append((fig, caption)) or out)
    return kept


def test_a_sweeps_axes_carry_units_no_offset_whole_run_counts_and_a_key_for_cells_without_a_value(drawn, tmp_path):
    pd = pytest.importorskip("pandas")
    nan = float("nan")
    grid = pd.DataFrame({"admittance.Dx": [1.0, 2.0, 1.0, 2.0], "admittance.Kx": [0.0, 0.0, 1.0, 1.0],
                         "peak_displacement": [2.488711, 2.488712, 2.488713, nan], "status": ["ok"] * 4})
    units = {"admittance.Dx": "N.s/m", "admittance.Kx": "N/m", "peak_displacement": "m"}
    figures.sweep_figure(grid, ["admittance.Dx", "admittance.Kx"], ["peak_displacement"], False, tmp_path / "a.png",
                         units)
    fig, caption = drawn[-1]
    heatmap, bar = fig.axes
    assert (heatmap.get_xlabel(), heatmap.get_ylabel(), heatmap.get_title()) == (
        "admittance.Dx [N.s/m]", "admittance.Kx [N/m]", "peak displacement [m]")
    fig.canvas.draw()
    assert bar.yaxis.get_offset_text().get_text() == ""  # values differing in the 6th decimal: no "1e-6+2.49"
    assert "Hatched cells: no run there gave a value" in caption

    seeds = pd.DataFrame({"settling_time": [0.5, nan, 0.7, 0.6, nan], "status": ["ok"] * 5})
    figures.sweep_figure(seeds, [], ["settling_time"], True, tmp_path / "b.png", {"settling_time": "s"})
    histogram = drawn[-1][0].axes[0]
    assert histogram.get_xlabel() == "settling time [s]"
    assert histogram.get_title() == "2 of 5 runs without a value"
    assert all(float(tick).is_integer() for tick in histogram.get_yticks())

    curve = pd.DataFrame({"admittance.Dx": [0.5, 0.5, 1.0, 1.0, 1.5, 1.5],
                          "settling_time": [nan, nan, 2.4971, 2.4972, 2.4973, nan], "status": ["ok"] * 6})
    figures.sweep_figure(curve, ["admittance.Dx"], ["settling_time"], True, tmp_path / "c.png", {"settling_time": "s"})
    line = drawn[-1][0].axes[0]
    assert (line.get_xlabel(), line.get_ylabel()) == ("admittance.Dx", "settling time [s]")
    assert line.get_title() == "3 of 6 runs without a value, left out of the curve"
    drawn[-1][0].canvas.draw()
    assert line.yaxis.get_offset_text().get_text() == ""  # values differing in the 4th decimal: no "+2.497"


def test_a_changed_runs_title_says_what_changed_below_the_published_description():
    from quadcosim.orchestrator.engine.options import RunOptions

    changed = experiments.differences(experiments.Setting(RunOptions(step_size=0.002), {"admittance.Kx": 2},
                                                          plant="nonlinear", native=True))
    title = experiments.title_of("fig7-force-k09", changed)
    published, changes = title.split("\n")
    assert published == experiments.title_of("fig7-force-k09") and "K = 0.9 N/m" in published
    assert changes == "changed from it: admittance.Kx=2, step=0.002, plant=nonlinear, native"


def test_the_3d_path_states_z_down_and_shows_start_and_goal_apart(drawn, native_archive, tmp_path):
    result = simulate(native_archive, "fig3-regulation", stop_time=5.0, progress=False)
    experiments.figure(result, experiments.title_of("fig3-regulation"), tmp_path / "f.png")
    fig, caption = drawn[-1]
    assert "z points down" in fig.get_suptitle() and "z points down" in caption
    assert "10 m below the start" in fig.get_suptitle()
    view = fig.axes[0]
    box = view.get_box_aspect()
    assert box[2] / box[0] <= 2.0 + 1e-9  # the 10 m drop is not a sliver beside 3 m across
    labels = [line.get_label() for line in view.get_lines()]
    assert {"start", "X_r at the end", "vehicle at the end"} <= set(labels)


def test_fig5s_multiplicity_labels_overlap_neither_each_other_nor_the_imaginary_axis(drawn, tmp_path):
    from quadcosim.orchestrator.reference import default_parameters

    figures.poles_figure(default_parameters("estimator"), tmp_path / "fig5.png")
    fig, _ = drawn[-1]
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes:
        boxes = [text.get_window_extent(renderer) for text in ax.texts if text.get_visible()]
        assert boxes, "no multiplicity is labelled"
        for i, first in enumerate(boxes):
            assert not any(first.overlaps(second) for second in boxes[i + 1:])
        axis = ax.transData.transform((0.0, 0.0))[0]  # the vertical line at Re s = 0, in pixels
        assert not any(box.x0 <= axis <= box.x1 for box in boxes)


def test_the_circle_summary_measures_a_known_amplitude_and_lag_on_part_of_a_turn_off_the_origin():
    """X_r a half-size copy of an off-centre circle X_d, 30° behind, over a window of 1.6 turns:
    |X_r| / R = 0.5 and a lag of 30°, whatever the window holds."""
    from quadcosim.orchestrator.engine.result import Result

    t = np.arange(0.0, 25.0, 1e-3)
    centre, radius = 1.5 - 0.7j, 2.0
    desired = centre + radius * np.exp(1j * t)
    reference = centre + 0.5 * radius * np.exp(1j * (t - np.radians(30.0)))
    columns = {"trajectory.xd": desired.real, "trajectory.yd": desired.imag, "admittance.xr": reference.real,
               "admittance.yr": reference.imag, "plant.x": desired.real, "plant.y": desired.imag}
    result = Result(list(columns), t, np.column_stack(list(columns.values())))
    _, ratio, lag, peak, final = figures.circle_summary("form", result, push_start=20.0)
    assert (ratio, lag, peak, final) == ("0.500", "30.0", "0.00", "0.000")


def test_a_users_ssv_is_titled_with_its_description_else_its_name(tmp_path):
    text = (ssp.DIR / "fig7-force-k09.ssv").read_text()
    described = tmp_path / "my-push.ssv"
    described.write_text(re.sub(r'(<ssv:ParameterSet[^>]*?) description="[^"]*"', r"\1", text)
                         .replace("<ssv:ParameterSet ", '<ssv:ParameterSet description="A softer push, K = 0.5" ', 1))
    assert experiments.title_of(described) == "A softer push, K = 0.5"
    bare = tmp_path / "bare.ssv"
    bare.write_text(re.sub(r'(<ssv:ParameterSet[^>]*?) description="[^"]*"', r"\1", text))
    assert experiments.title_of(bare) == "bare"


def legends_over_lines(fig) -> list[str]:
    """Each legend box of ``fig`` that covers a point of a drawn line, of any panel: matplotlib gives the box's
    extent and every point's, in pixels, once the figure is drawn (a 3-D line's points as projected)."""
    fig.canvas.draw()
    legends = [*(ax.get_legend() for ax in fig.axes if ax.get_legend() is not None), *fig.legends]
    covered = []
    for legend in legends:
        box = legend.get_window_extent()
        for ax in fig.axes:
            for line in ax.get_lines():
                points = line.get_transform().transform(np.asarray(line.get_xydata(), dtype=float))
                inside = ((box.x0 < points[:, 0]) & (points[:, 0] < box.x1)
                          & (box.y0 < points[:, 1]) & (points[:, 1] < box.y1))
                if inside.any():
                    texts = [t.get_text() for t in legend.get_texts()]
                    covered.append(f"the legend of {texts} covers {inside.sum()} points of {line.get_label()!r}")
    return covered


@pytest.mark.slow
def test_no_legend_of_paper_covers_a_curve_and_each_comparison_can_be_told_apart(drawn, cache, native_archive,
                                                                                   tmp_path):
    """Every figure that ``quadcosim paper`` draws, each legend against every line's every point; and what each
    figure compares is drawn so that a reader can tell the curves apart."""
    experiments.paper(tmp_path / "out", progress=False, native=True)
    assert len(drawn) >= 10
    for fig, _caption in drawn:
        assert legends_over_lines(fig) == [], fig.get_suptitle()
        changed = [line for line in fig.get_suptitle().splitlines() if line.startswith("changed from it")]
        # what paper --native changes, and the tracking run's own change: nothing else (no system=quadcopter)
        assert changed in ([], ["changed from it: native"],
                           ["changed from it: admittance.track_desired_motion=True, native"]), fig.get_suptitle()
    by_title = {fig.get_suptitle(): fig for fig, _ in drawn}
    fig8 = next(f for f, c in drawn if f.get_suptitle().startswith("Fig. 8: ") and c.startswith("Top: x and y"))
    force = {line.get_label(): line.get_color() for line in fig8.axes[2].get_lines()}
    assert force["Fx push"] == force["Fx estimated"] != force["Fy push"] == force["Fy estimated"]
    forms = by_title["Fig. 8 with each form of the admittance"]
    paths, histories = forms.axes[:2], forms.axes[2:]  # row by row
    for row in (paths, histories):
        assert row[0].get_xlim() == row[1].get_xlim() and row[0].get_ylim() == row[1].get_ylim()
    for ax in forms.axes:  # X_d wider than X_r, so that it shows where X_r runs on it
        desired, reference = ax.get_lines()[:2]
        assert desired.get_linewidth() > 2 * reference.get_linewidth()
    [vehicles] = [f for f, c in drawn if "Bottom: the nonlinear vehicle's value less the linear's" in c
                  and "K = 0.9 N/m, X_d at the origin" in f.get_suptitle()]
    top_x, bottom_x = vehicles.axes[0], vehicles.axes[3]
    linear, nonlinear = (line.get_ydata(orig=True) for line in top_x.get_lines())
    n = min(len(linear), len(nonlinear))
    np.testing.assert_array_equal(bottom_x.get_lines()[0].get_ydata(orig=True), nonlinear[:n] - linear[:n])
    assert 1e-4 < np.abs(nonlinear[:n] - linear[:n]).max() < 0.1  # centimetres apart: too close to tell above


def test_no_legend_of_plot_or_a_sweep_covers_a_curve(drawn, native_archive, tmp_path):
    pd = pytest.importorskip("pandas")
    result = simulate(native_archive, "fig8-circle-force", progress=False)
    figures.signals_figure(result, ["plant.x", "admittance.xr", "estimator.Fx", "estimator.Fy"], "plot",
                           tmp_path / "p.png")
    frame = pd.DataFrame({"admittance.Dx": np.repeat([0.5, 1.0, 1.5, 2.0], 3),
                          "peak_displacement": np.linspace(2.6, 1.4, 12), "status": ["ok"] * 12})
    figures.sweep_figure(frame, ["admittance.Dx"], ["peak_displacement"], True, tmp_path / "s.png")
    for fig, _caption in drawn:
        assert legends_over_lines(fig) == []


@pytest.mark.slow
def test_papers_figures_say_nothing_changed_but_the_other_forms(drawn, cache, tmp_path):
    """``quadcosim paper`` runs the published experiments: no figure's title has a "changed from it" line, but
    the run of Fig. 8 in the other form of the admittance, which says so."""
    experiments.paper(tmp_path / "out", progress=False)
    assert len(drawn) >= 10
    changed = [fig.get_suptitle().splitlines()[-1] for fig, _ in drawn if "changed from it" in fig.get_suptitle()]
    assert changed == ["changed from it: admittance.track_desired_motion=True"]
