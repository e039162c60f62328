"""The figures: drawn with only the points their pixels need, and not drawn (nor matplotlib loaded) when not
wanted; the light commands load neither matplotlib nor scipy."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from quadcosim.orchestrator import experiments, figures
from quadcosim.orchestrator.master import simulate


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


def modules_loaded_by(*arguments: str, cwd: Path) -> set[str]:
    """The top-level packages that ``quadcosim ARGUMENTS`` has imported when it ends."""
    code = ("import sys; from quadcosim.orchestrator.cli import main\n"
            "try:\n    main(sys.argv[1:])\nexcept SystemExit:\n    pass\n"
            "print(' '.join(sorted({m.partition('.')[0] for m in sys.modules})), file=sys.stderr)")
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
