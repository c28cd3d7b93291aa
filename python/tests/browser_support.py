"""What the browser tests share (test_browser.py, test_cross_origin.py): a real
``spots-cli serve`` on a free port, headless Chromium through Selenium, and polling with a
deadline (never a fixed sleep).

Needs Debian's ``chromium`` and ``chromium-driver`` (scripts/install-deps.sh installs them)
and Selenium (scripts/build-python.sh). Screenshots go to ``target/browser/``.
"""

from __future__ import annotations

import json
import os
import queue
import re
import shutil
import subprocess
import threading
import time
import urllib.error
import urllib.request
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any, TypeVar

import pytest
from conftest import REPO, cli_binary
from selenium import webdriver
from selenium.common.exceptions import StaleElementReferenceException, WebDriverException
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By
from selenium.webdriver.remote.webdriver import WebDriver

SHOTS = REPO / "target" / "browser"
CHROME_FLAGS = [
    "--headless=new",
    "--no-sandbox",
    "--disable-dev-shm-usage",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--window-size=1280,800",
]

ANSI = re.compile(r"\x1b\[[0-9;]*m")  # colours, if the log has them

T = TypeVar("T")


def wait_until(what: str, check: Callable[[], T | None], timeout: float = 30.0) -> T:
    """Polls ``check`` until it returns something truthy, and returns that."""
    deadline = time.monotonic() + timeout
    last: Exception | None = None
    while time.monotonic() < deadline:
        try:
            value = check()
            if value:
                return value
        except (StaleElementReferenceException, WebDriverException) as e:
            last = e  # the list was redrawn under us, or the page is still loading
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout:g} s waiting for {what} (last error: {last})")


@contextmanager
def serve(args: Sequence[str] = ()) -> Iterator[str]:
    """Runs ``spots-cli serve --addr 127.0.0.1:0 --assets assets ARGS`` and yields its URL
    (``$SPOTS_SERVE_URL`` instead, when set and no ARGS are asked for). The LLM's settings are
    removed from its environment: a proposal with ``"reasoner": "llm"`` falls back to the
    embedded reasoner at once, with a warning."""
    given = os.environ.get("SPOTS_SERVE_URL")
    if given and not args:
        yield given.rstrip("/")
        return
    cli = cli_binary()
    if cli is None or not cli.is_file():
        pytest.skip("no spots-cli binary (cargo build --release -p spots-cli, or $SPOTS_CLI)")
    env = {
        k: v
        for k, v in os.environ.items()
        if not k.startswith(("SPOTS_LLM", "OPENAI", "SPOTS_TOKEN"))
    }
    proc = subprocess.Popen(
        [str(cli), "serve", "--addr", "127.0.0.1:0", "--assets", str(REPO / "assets"), *args],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,  # the listening line is on stderr; both are read, in case
        text=True,
        env=env,
    )
    # A thread drains the output (so the server never blocks on a full pipe) and hands over
    # its lines.
    lines: queue.Queue[str | None] = queue.Queue()
    log: list[str] = []

    def drain() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            log.append(line)
            lines.put(line)
        lines.put(None)

    threading.Thread(target=drain, daemon=True).start()
    try:
        url = None
        deadline = time.monotonic() + 60
        while url is None:
            try:
                line = lines.get(timeout=max(0.1, deadline - time.monotonic()))
            except queue.Empty:
                line = None
            if line is None:
                pytest.fail(f"spots-cli serve did not say where it listens:\n{''.join(log)}")
            m = re.search(r"listening on (http://[^\s\x1b]+)", ANSI.sub("", line))
            if m:
                url = m.group(1).rstrip("/")
        yield url
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@contextmanager
def chromium() -> Iterator[WebDriver]:
    """Headless Chromium (Debian's chromium and chromium-driver), WebGL on SwiftShader."""
    binary = shutil.which("chromium") or "/usr/bin/chromium"
    driver_path = shutil.which("chromedriver") or "/usr/bin/chromedriver"
    for path in (binary, driver_path):
        if not os.path.isfile(path):
            pytest.fail(
                f"{path} is missing: run scripts/install-deps.sh (chromium, chromium-driver)"
            )
    options = webdriver.ChromeOptions()
    options.binary_location = binary
    for flag in CHROME_FLAGS:
        options.add_argument(flag)
    # The page's console, for browser_log().
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(driver_path), options=options)
    try:
        yield driver
    finally:
        driver.quit()


def page_state(driver: WebDriver) -> dict[str, Any]:
    """What the page says it shows: ``body``'s data attributes."""
    data: dict[str, Any] = driver.execute_script("return Object.assign({}, document.body.dataset)")
    return data


def rows(driver: WebDriver) -> list[str]:
    """The texts of the list's rows, in order."""
    return [li.text for li in driver.find_elements(By.CSS_SELECTOR, "#poses li[data-index]")]


def screenshot(driver: WebDriver, name: str) -> None:
    SHOTS.mkdir(parents=True, exist_ok=True)
    driver.save_screenshot(str(SHOTS / name))


@contextmanager
def on_failure(driver: WebDriver, name: str) -> Iterator[None]:
    """Runs the block; if it raises, leaves :func:`failed`'s screenshot and log, and re-raises."""
    try:
        yield
    except BaseException:
        failed(driver, name)
        raise


def failed(driver: WebDriver, name: str) -> None:
    """What a failed test leaves: the screenshot, and the page's console beside it."""
    screenshot(driver, name)
    try:
        entries = driver.get_log("browser")
    except WebDriverException:
        entries = []
    log = "\n".join(f"{e.get('level')} {e.get('message')}" for e in entries)
    try:
        resources = driver.execute_script(
            "return performance.getEntriesByType('resource')"
            ".map(e => `${e.name} ${Math.round(e.startTime)} ${Math.round(e.duration)} ms`)"
        )
        log += "\nrequests:\n" + "\n".join(resources)
    except WebDriverException:
        pass
    (SHOTS / name).with_suffix(".log").write_text(log + "\n")


def http_json(url: str, token: str | None = None) -> Any:
    """GETs ``url`` and parses its JSON (``urllib.error.HTTPError`` on an error status)."""
    request = urllib.request.Request(url, headers={"Accept": "application/json"})
    if token:
        request.add_header("Authorization", f"Bearer {token}")
    with urllib.request.urlopen(request, timeout=30) as response:
        return json.load(response)


def fetch_tested(server: str, proposal_id: str, token: str | None = None) -> list[dict[str, Any]]:
    """Every tested candidate of a done proposal: ``GET .../tested`` page by page (or, from a
    server older than that endpoint, ``result.tested`` of its state)."""
    base = f"{server}/v1/proposals/{proposal_id}"
    items: list[dict[str, Any]] = []
    try:
        while True:
            page = http_json(f"{base}/tested?offset={len(items)}&limit=5000", token)
            items.extend(page["items"])
            if len(items) >= page["total"] or not page["items"]:
                return items
    except urllib.error.HTTPError as e:
        if e.code != 404 or items:
            raise
    tested: list[dict[str, Any]] = http_json(base, token)["result"]["tested"]
    return tested
