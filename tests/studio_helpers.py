"""Starting a real `cosim studio` server for the studio tests, and the headless Chromium they drive."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

PROJECT_ROOT = Path(__file__).resolve().parent.parent
#: the pair these tests were written against: Playwright from PyPI, Chromium from Debian's package
PINNED_PLAYWRIGHT = "1.65.3"
PINNED_CHROMIUM_MAJOR = 156
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class StudioServer:
    """`cosim studio --root ROOT --port P --no-browser` as a child process (the real command)."""

    def __init__(self, root: Path, extra: list[str] = ()) -> None:
        self.root = root
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}/"
        env = {**os.environ, "PYTHONPATH": str(PROJECT_ROOT)}
        self.log = open(root / "studio.log", "w")
        self.proc = subprocess.Popen([sys.executable, "-m", "cosim.cli", "studio", "--root", str(root), "--port",
                                      str(self.port), "--no-browser", *extra], stdout=self.log,
                                     stderr=subprocess.STDOUT, env=env, cwd=PROJECT_ROOT)
        end = time.monotonic() + 30
        while time.monotonic() < end:
            try:
                socket.create_connection(("127.0.0.1", self.port), 0.2).close()
                return
            except OSError:
                if self.proc.poll() is not None:
                    break
                time.sleep(0.1)
        self.stop()
        raise RuntimeError(f"the studio did not start: {(root / 'studio.log').read_text()}")

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        self.log.close()


def require_browser() -> None:
    """Skip without Playwright or Debian's Chromium, unless COSIM_REQUIRE_BROWSER=1 (.ci/run), where it fails."""
    missing = []
    try:
        import playwright  # noqa: F401
    except ImportError:
        missing.append("the playwright package (pip install -e '.[test]')")
    if not (Path(CHROMIUM).exists() and shutil.which(CHROMIUM)):
        missing.append(f"{CHROMIUM} (apt-get install chromium)")
    if missing:
        msg = "the studio's browser tests need " + " and ".join(missing)
        if os.environ.get("COSIM_REQUIRE_BROWSER") == "1":
            pytest.fail(msg + " (COSIM_REQUIRE_BROWSER=1: they must be there)")
        pytest.skip(msg)


def version_drift(playwright_version: str, chromium_version: str) -> str | None:
    """A sentence naming the drift from the pinned Playwright/Chromium pair, or None when it is the pinned pair."""
    major = int(chromium_version.split(".")[0]) if chromium_version.split(".")[0].isdigit() else -1
    if playwright_version == PINNED_PLAYWRIGHT and major == PINNED_CHROMIUM_MAJOR:
        return None
    return (f"VERSION DRIFT: these tests pin Playwright {PINNED_PLAYWRIGHT} driving Debian's Chromium "
            f"{PINNED_CHROMIUM_MAJOR}, but found Playwright {playwright_version} and Chromium {chromium_version}; "
            "if a browser test fails, suspect the pair first (pin them again in pyproject.toml and "
            "tests/studio_helpers.py once checked)")


def wait_page(page, js: str, timeout: float, shown: tuple[str, ...]) -> None:
    """page.wait_for_function, failing with what the page shows in the `shown` elements when it times out."""
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    try:
        page.wait_for_function(js, timeout=timeout)
    except PlaywrightTimeout:
        texts = {sel: page.inner_text(sel) for sel in shown}
        raise AssertionError(f"timed out waiting for {js}; the page shows {texts}") from None


def screenshot(page, folder: Path, name: str) -> Path:
    """folder/name.png; COSIM_STUDIO_SHOTS=DIR keeps a copy there too."""
    out = folder / f"{name}.png"
    page.screenshot(path=str(out))
    keep = os.environ.get("COSIM_STUDIO_SHOTS")
    if keep:
        Path(keep).mkdir(parents=True, exist_ok=True)
        shutil.copy(out, Path(keep) / out.name)
    return out


def click_px(page, c: float, r: float) -> None:
    """A real mouse move and click on the map image's pixel (column c, row r)."""
    x, y = page.evaluate("([c, r]) => window.studio.pxToPage(c, r)", [c, r])
    page.mouse.move(x, y, steps=3)
    page.mouse.click(x, y)


def draw_polygon(page, cls: str, corners: list[tuple[float, float]], timeout: float = 30000) -> None:
    """Draw one polygon of the drawing class `cls` by clicks on its corners (pixels), closed on the first, and
    wait until the drawing holds it."""
    count = f"(window.studio.editor.currentDrawing()['{cls}'] || []).length"
    before = page.evaluate(count)
    page.select_option("#poly-class", cls)
    page.click("#draw")
    for c, r in corners:
        click_px(page, c, r)
    click_px(page, *corners[0])  # back on the first vertex closes the polygon
    wait_page(page, f"{count} === {before + 1}", timeout, ("#status", "#toasts"))
