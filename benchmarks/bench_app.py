"""The page's redraw: from a changed value to the redrawn panels, in Chromium.

    python benchmarks/bench_app.py [--changes 10] [--fmus native pythonfmu]

For fig7-force-k09 and fig8-circle-force, with the native FMUs and with the pythonfmu ones, it serves
``quadcosim app``, opens the page in the system's Chromium (headless, driven by Playwright) and types a new
stiffness K_x ``--changes`` times, each a value not run before (no cached result).  It prints, for each,
the median, the fastest and the slowest time from the Enter that commits the value to the end of the
redraw of the panels (Plotly's ``plotly_afterplot``), by the page's own clock, and the median of the run
alone, as the page reports it.  Needs ``pip install playwright`` and ``apt install chromium``.
"""

from __future__ import annotations

import argparse
import re
import statistics

from quadcosim.orchestrator.app.browser import choose, chromium, served, settled, timed_change

EXPERIMENTS = ("fig7-force-k09", "fig8-circle-force")


def measure(address: str, browser: object, experiment: str, changes: int) -> tuple[list[float], list[float]]:
    """The redraw times and the page's run times of ``changes`` new values of K_x [s]."""
    tab = browser.new_page(viewport={"width": 1400, "height": 1000})
    tab.goto(address)
    settled(tab)
    choose(tab, experiment)
    redraws, runs = [], []
    for k in range(changes + 1):  # the first change warms the page's path up, and is left out
        value = f"{0.3 + 0.0137 * k:.4f}".rstrip("0")
        seconds = timed_change(tab, "admittance.Kx", value, f"Kx={float(value)!r}")
        run = float(re.search(r"run in ([0-9.]+) s", settled(tab, f"Kx={float(value)!r}")).group(1))
        if k:
            redraws.append(seconds)
            runs.append(run)
    tab.close()
    return redraws, runs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--changes", type=int, default=10, help="changes of K_x for each median (default 10)")
    parser.add_argument("--fmus", nargs="+", choices=("native", "pythonfmu"), default=["native", "pythonfmu"])
    args = parser.parse_args()
    print(f"{'experiment':20s} {'FMUs':10s} {'redraw median':>14s} {'fastest':>8s} {'slowest':>8s} "
          f"{'run median':>11s}   (seconds, {args.changes} changes of K_x each)")
    with chromium() as browser:
        for fmus in args.fmus:
            with served(f"--{fmus}") as address:
                for experiment in EXPERIMENTS:
                    redraws, runs = measure(address, browser, experiment, args.changes)
                    print(f"{experiment:20s} {fmus:10s} {statistics.median(redraws):14.3f} {min(redraws):8.3f} "
                          f"{max(redraws):8.3f} {statistics.median(runs):11.3f}", flush=True)


if __name__ == "__main__":
    main()
