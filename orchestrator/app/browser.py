"""The page driven from a script, as the tests and the benchmark drive it: ``quadcosim app`` in a process of its
own, Chromium (the system's, headless) driven by Playwright, and what the page draws read back from Plotly's
graph objects.

    with served() as address, chromium() as browser:
        tab = browser.new_page(); tab.goto(address); settled(tab)
        set_value(tab, "admittance.Kx", "0"); settled(tab, "Kx=0.0")
        t, x = drawn(tab, "plant.x")

Playwright (``pip install playwright``) is not a dependency of the app; nor is its download of a browser
needed: `chromium` runs the one on PATH (Debian: ``apt install chromium``).
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from collections.abc import Iterator, Mapping
from contextlib import contextmanager

import numpy as np

#: Chromium's flags for a machine without a display, a GPU or a network: no background connections, which a
#: closed network refuses, and no sandbox of its own (it may run as root in a container).
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-first-run")
#: How long a run and its redraw may take before a wait gives up [ms]: a first run builds the FMUs.
PATIENCE = 120_000


def chromium_path() -> str | None:
    """The system's Chromium, if there is one."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


@contextmanager
def served(*arguments: str, env: Mapping[str, str] | None = None) -> Iterator[str]:
    """``quadcosim app --port 0 ARGUMENTS`` in its own process (in ``env``, by default this one's), and the
    address it prints; stopped after."""
    process = subprocess.Popen([sys.executable, "-m", "quadcosim.orchestrator.cli", "app", "--port", "0",
                                *arguments], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        line = process.stdout.readline()
        found = re.search(r"http://127\.0\.0\.1:\d+/", line)
        if not found:
            raise RuntimeError(f"quadcosim app printed {line!r}; stderr: {process.stderr.read()}")
        yield found.group(0)
        if process.poll() is not None:
            raise RuntimeError(f"quadcosim app ended with {process.returncode}: {process.stderr.read()}")
    finally:
        process.terminate()
        process.wait(timeout=60)


@contextmanager
def chromium() -> Iterator[object]:
    """The system's Chromium, headless, as a Playwright browser."""
    from playwright.sync_api import sync_playwright

    path = chromium_path()
    if path is None:
        raise RuntimeError("no chromium on PATH (Debian or Ubuntu: apt install chromium)")
    with sync_playwright() as driver:
        browser = driver.chromium.launch(executable_path=path, args=list(CHROMIUM_FLAGS))
        try:
            yield browser
        finally:
            browser.close()


def field(name: str) -> str:
    """The CSS selector of a parameter's number, switch or choice (Dash writes a dict id as sorted JSON)."""
    return f"[id='{json.dumps({'name': name, 'type': 'value'}, separators=(',', ':'))}']"


def settled(tab: object, contains: str = "") -> str:
    """The page's message, once it reports a finished run (or a refusal) that contains ``contains``."""
    tab.wait_for_function("([text]) => { const m = document.getElementById('message');"
                          " return m && /\\b(ok|refused)\\b/.test(m.className) && m.textContent.includes(text); }",
                          arg=[contains], timeout=PATIENCE)
    return tab.inner_text("#message")


def choose(tab: object, experiment: str) -> None:
    """Choose ``experiment`` in the page's list, and wait for its published run."""
    tab.click("#experiment")
    tab.get_by_role("option", name=re.compile(f"^{re.escape(experiment)}:")).click()
    settled(tab, f"{experiment}, published")


def set_value(tab: object, name: str, value: str) -> None:
    """Type ``value`` into parameter ``name``'s number and press Enter, as a user does."""
    tab.fill(field(name), value)
    tab.press(field(name), "Enter")


def drawn(tab: object, signal: str, graph: str = "graph") -> tuple[np.ndarray, np.ndarray]:
    """The curve of ``signal`` (not a pinned run's) as the Plotly graph ``graph`` holds it."""
    xy = tab.evaluate("([graph, signal]) => { const gd = document.querySelector('#' + graph + ' .js-plotly-plot');"
                      " const t = gd.data.find(t => t.meta && t.meta.signal === signal && !t.meta.pinned);"
                      " return [Array.from(t.x), Array.from(t.y)]; }", [graph, signal])
    return np.array(xy[0]), np.array(xy[1])


def timed_change(tab: object, name: str, value: str, title_end: str) -> float:
    """Seconds from the Enter that commits ``value`` to parameter ``name`` to the end of the redraw whose title
    ends with ``title_end``, by the page's own clock (``performance.now``)."""
    tab.evaluate("([selector, end]) => { window.quadcosimRedraw = new Promise(resolve => {"
                 " const gd = document.querySelector('#graph .js-plotly-plot');"
                 " let pressed = null;"
                 " document.querySelector(selector).addEventListener('keydown',"
                 "   e => { if (e.key === 'Enter') { pressed = performance.now(); } }, {once: true});"
                 " const drawn = () => { if (pressed !== null && gd.layout.title.text.endsWith(end)) {"
                 "   gd.removeListener('plotly_afterplot', drawn); resolve(performance.now() - pressed); } };"
                 " gd.on('plotly_afterplot', drawn); }); }", [field(name), title_end])
    set_value(tab, name, value)
    return tab.evaluate("() => window.quadcosimRedraw") / 1000.0
