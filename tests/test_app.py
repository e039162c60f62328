"""``quadcosim app`` in a real browser: Debian's Chromium, headless, driven by Playwright.

The page is served by ``quadcosim app`` as a user starts it, on a free port of 127.0.0.1.  What the page
draws is read back from Plotly's own graph objects and held to ``quadcosim run``'s CSV of the same setting,
an independent path through the command line, a fresh load of the FMUs and the CSV writer.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import shared_build

from quadcosim.orchestrator import metrics
from quadcosim.orchestrator.app.browser import choose, chromium, chromium_path, drawn, field, served, set_value, settled
from quadcosim.orchestrator.app.session import Session
from quadcosim.orchestrator.builds import cached_build
from quadcosim.orchestrator.engine.result import read_result

pytest.importorskip("dash")
pytest.importorskip("playwright.sync_api")

NATIVE = shutil.which("cc") is not None
if chromium_path() is None:
    if os.environ.get("CI"):
        raise RuntimeError("CI tests the app in Debian's chromium: apt install chromium")
    pytest.skip("no chromium to drive (apt install chromium)", allow_module_level=True)


@pytest.fixture(scope="module")
def user_cache(build_dir, tmp_path_factory):
    """A user cache holding this session's builds (the native one where a C compiler is), for the servers."""
    folder = tmp_path_factory.mktemp("app-cache")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("XDG_CACHE_HOME", str(folder))
        shutil.copytree(build_dir, cached_build())
        if NATIVE:
            shutil.copytree(shared_build(tmp_path_factory, "native", native=True), cached_build(native=True))
    return {**os.environ, "XDG_CACHE_HOME": str(folder)}


@pytest.fixture(scope="module")
def server(user_cache):
    with served(env=user_cache) as address:
        yield address


@pytest.fixture(scope="module")
def browser():
    with chromium() as opened:
        yield opened


@pytest.fixture
def page(browser, server):
    tab = browser.new_page(viewport={"width": 1400, "height": 1000}, accept_downloads=True)
    tab.goto(server)
    settled(tab)
    yield tab
    tab.close()


def run_cli(*arguments: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "quadcosim.orchestrator.cli", "--quiet", "run", *arguments],
                          capture_output=True, text=True, timeout=600)


def test_k_set_to_zero_on_the_page_draws_the_peak_that_quadcosim_run_writes(page, tmp_path):
    choose(page, "fig7-force-k09")
    page.click("#pin")  # the published run, to compare with (and for the docs' picture)
    set_value(page, "admittance.Kx", "0")
    settled(page, "Kx=0.0")
    t, x = drawn(page, "plant.x")
    native = ["--native"] if NATIVE else []
    done = run_cli("fig7-force-k09", *native, "--set", "admittance.Kx=0", "--no-figure", "--out", str(tmp_path))
    assert done.returncode == 0, done.stderr
    written = np.genfromtxt(tmp_path / "fig7-force-k09--admittance.Kx=0,native.csv" if NATIVE else
                            tmp_path / "fig7-force-k09--admittance.Kx=0.csv", delimiter=",", names=True)
    assert np.max(np.abs(x)) == np.max(np.abs(written["plantx"]))
    assert t[0] == written["time"][0] and t[-1] == written["time"][-1]
    # every point drawn is one of the run's, at its time
    at = np.searchsorted(written["time"], t)
    assert np.array_equal(written["time"][at], t) and np.array_equal(written["plantx"][at], x)
    # the metrics shown are those of the run written
    ran = read_result(tmp_path / ("fig7-force-k09--admittance.Kx=0,native.csv" if NATIVE else
                                  "fig7-force-k09--admittance.Kx=0.csv"))
    for name, metric in metrics.METRICS.items():
        shown = page.inner_text(f"[data-metric='{name.replace('_', ' ')}']")
        value = metric(ran)
        assert shown == ("—" if np.isnan(value) else f"{value:.4g} {metrics.METRIC_UNITS[name]}"), name
    # and the page's own command line says the same run
    assert page.inner_text("#command") == ("quadcosim run fig7-force-k09 " + "--native " * NATIVE
                                           + "--set=admittance.Kx=0.0")
    if os.environ.get("QUADCOSIM_APP_SCREENSHOT"):  # docs/app.md's picture
        page.wait_for_function("() => document.querySelector('#graph .js-plotly-plot').data"
                               ".some(t => t.meta && t.meta.pinned)")
        page.screenshot(path=os.environ["QUADCOSIM_APP_SCREENSHOT"], clip={"x": 0, "y": 0, "width": 1400,
                                                                           "height": 900})


def test_a_refused_value_shows_its_message_in_place(page):
    set_value(page, "admittance.Mx", "0")
    message = settled(page, "refused")
    assert page.get_attribute("#message", "class") == "message refused"
    assert "parameter Mx = 0.0 is refused: it must be > 0" in message
    assert "Traceback" not in page.content()
    set_value(page, "admittance.Mx", "")
    assert "admittance.Mx: enter a value" in settled(page, "enter a value")
    choose(page, "fig7-force-k09")
    set_value(page, "human.amplitude_x", "1e9")  # a push that throws the vehicle past the bound
    assert settled(page, "divergence").startswith("fig7-force-k09, amplitude_x=1000000000.0: divergence: human.Fx = "
                                                  "1000000000.0 at t = 1 s")
    assert page.get_attribute("#message", "class") == "message refused"
    t, _ = drawn(page, "plant.x")  # what was computed, up to the divergence
    assert t[-1] == 1.0


@pytest.mark.slow
def test_a_users_ssv_and_archive_join_the_experiments(browser, user_cache, archive, tmp_path):
    ssv = tmp_path / "softer-push.ssv"
    ssv.write_text((Path(__file__).parents[1] / "ssp" / "fig7-force-k09.ssv").read_text()
                   .replace('name="fig7-force-k09"', 'name="softer-push"').replace('"3.0"', '"1.5"'))
    with served(str(ssv), str(archive), env=user_cache) as address:
        tab = browser.new_page(viewport={"width": 1400, "height": 1000})
        tab.goto(address)
        settled(tab)
        choose(tab, "softer-push")
        _, x = drawn(tab, "plant.x")
        assert tab.inner_text("#command") == f"quadcosim run {ssv}" + " --native" * NATIVE
        done = run_cli(str(ssv), *(["--native"] if NATIVE else []), "--no-figure", "--out", str(tmp_path / "run"))
        assert np.max(x) == np.max(read_result(done.stdout.split()[-1])["plant.x"])
        choose(tab, "quadcopter: fig6-force-k0")
        assert tab.inner_text("#command") == f"quadcosim run fig6-force-k0 --system {archive}"
        assert tab.locator(field("run.vehicle")).count() == 0  # an archive brings its own vehicle
        tab.close()


@pytest.mark.slow
def test_the_downloaded_ssv_and_csv_are_the_run_on_the_page(page, tmp_path):
    choose(page, "fig6-force-k0")
    set_value(page, "admittance.Dx", "2.5")
    settled(page, "Dx=2.5")
    with page.expect_download() as ssv:
        page.click("#download-ssv")
    with page.expect_download() as csv:
        page.click("#download-csv")
    ssv_file, csv_file = tmp_path / ssv.value.suggested_filename, tmp_path / csv.value.suggested_filename
    ssv.value.save_as(ssv_file)
    csv.value.save_as(csv_file)
    done = run_cli(str(ssv_file), *(["--native"] if NATIVE else []), "--no-figure", "--out", str(tmp_path / "run"))
    assert done.returncode == 0, done.stderr
    ran, downloaded = read_result(done.stdout.split()[-1]), read_result(csv_file)
    assert ran.names == downloaded.names
    for name in ran.names:
        assert np.array_equal(ran[name], downloaded[name]), name


def test_the_page_loads_nothing_from_outside_127_0_0_1(browser, server):
    tab = browser.new_page()
    asked: list[str] = []
    tab.on("request", lambda request: asked.append(request.url))
    tab.goto(server)
    settled(tab)
    tab.click("#diagram .points path >> nth=3", force=True)
    tab.wait_for_selector(".parameters")
    tab.close()
    assert asked and all(url.startswith(server) or url.startswith(("data:", "blob:")) for url in asked), \
        [u for u in asked if not u.startswith(server)]


@pytest.mark.slow
def test_a_slider_moved_sets_its_number_and_runs(page):
    choose(page, "fig7-force-k09")
    slider = page.locator(field("admittance.Kx").replace('"type":"value"', '"type":"slider"')).bounding_box()
    page.mouse.click(slider["x"] + 0.8 * slider["width"], slider["y"] + slider["height"] / 2)  # 80% of 0 to 5 N/m
    value = float(page.input_value(field("admittance.Kx")))
    assert abs(value - 4.0) < 0.1 and f"Kx={value!r}:" in settled(page, "Kx=")


@pytest.mark.slow
def test_a_pinned_run_stays_under_the_next_ones(page):
    choose(page, "fig7-force-k09")
    page.click("#pin")
    set_value(page, "admittance.Ky", "0.2")
    settled(page, "Ky=0.2")
    page.wait_for_function("() => document.querySelector('#graph .js-plotly-plot').data"
                           ".some(t => t.meta && t.meta.pinned)")
    names = page.evaluate("() => document.querySelector('#graph .js-plotly-plot').data.map(t => t.name)")
    assert "pinned published: y vehicle" in names and "y vehicle" in names
    page.click("#clear")
    page.wait_for_function("() => !document.querySelector('#graph .js-plotly-plot').data"
                           ".some(t => t.meta && t.meta.pinned)")


@pytest.mark.slow
def test_a_block_of_the_diagram_lists_its_parameters_and_plots_its_signals(page):
    page.click("#diagram .points path >> nth=4", force=True)  # the plant, fourth of Fig. 2's blocks
    page.wait_for_selector(".parameters")
    assert page.inner_text(".block h3").startswith("plant (Plant)")
    rows = page.inner_text(".parameters")
    assert re.search(r"noise_variance_position\s+0\.001\s+m2", rows)
    page.get_by_label("plant.theta").check()
    page.wait_for_function("() => { const gd = document.querySelector('#signals .js-plotly-plot');"
                           " return gd && gd.data.length === 1; }")
    _, theta = drawn(page, "plant.theta", graph="signals")
    assert theta.size > 100 and np.isfinite(theta).all() and np.ptp(theta) > 0


@pytest.mark.slow
def test_the_server_survives_twenty_rapid_changes_and_a_closed_tab(browser, server):
    tab = browser.new_page()
    tab.goto(server)
    settled(tab)
    for k in range(20):  # without waiting for a run
        tab.fill(field("admittance.Kx"), f"{0.05 * k:.2f}")
        tab.press(field("admittance.Kx"), "Enter")
    tab.close()
    again = browser.new_page()
    again.goto(server)
    settled(again)
    choose(again, "fig7-force-k09")
    set_value(again, "admittance.Kx", "0.7")
    assert "Kx=0.7" in settled(again, "Kx=0.7")
    again.get_by_label("nonlinear").check()
    assert "Kx=0.7, nonlinear" in settled(again, "nonlinear")
    assert "--plant=nonlinear" in again.inner_text("#command")
    again.close()


def test_the_session_runs_what_quadcosim_run_runs(tmp_path):
    """Differential: the page's loaded, reset system against a fresh run of the command line."""
    session = Session(native=NATIVE)
    try:
        for k in (0.0, 0.5):  # the second run is on the reset FMUs
            outcome = session.run("fig7-force-k09", {"admittance.Kz": k, "run.noise": ["on"]})
        assert outcome.message == "" and outcome.label == "Kz=0.5"
        done = run_cli("fig7-force-k09", *(["--native"] if NATIVE else []), "--set", "admittance.Kz=0.5",
                       "--no-figure", "--out", str(tmp_path))
        written = read_result(done.stdout.split()[-1])
        for name in written.names:
            assert np.array_equal(outcome.result[name], written[name]), name
        off = session.run("fig7-force-k09", {"run.noise": []})
        assert off.command.endswith("--set=plant.noise_variance_position=0.0 --set=plant.noise_variance_attitude=0.0")
        assert np.array_equal(off.result["plant.meas_x"], off.result["plant.x"])  # no noise: y = C xi
    finally:
        session.close()


@pytest.mark.parametrize(("arguments", "said"), [
    (["--port", "70000"], "port 70000 is not a TCP port"),
    (["no-such.ssv"], "no-such.ssv"),
])
def test_a_bad_start_is_one_line(arguments, said):
    done = subprocess.run([sys.executable, "-m", "quadcosim.orchestrator.cli", "app", *arguments],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 1 and said in done.stderr and "Traceback" not in done.stderr


def test_sigterm_stops_the_server_and_says_so(user_cache):
    process = subprocess.Popen([sys.executable, "-m", "quadcosim.orchestrator.cli", "app", "--port", "0"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=user_cache)
    assert "http://127.0.0.1:" in process.stdout.readline()
    process.terminate()
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 0 and stderr.strip().endswith("quadcosim app: stopped"), stderr
