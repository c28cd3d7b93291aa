"""The operator station (#14, docs/serve.md) in a real browser.

Starts ``spots-cli serve``, proposes the category shelf with :class:`spots.Client`, and drives
the page (web/, embedded in the binary) in headless Chromium through Selenium: the WebGL view
draws, the list shows the returned poses, an instruction typed on the page re-ranks them, and
a pose clicked and confirmed on the page is exactly the pose a robot waiting with
``Proposal.wait_for_choice`` receives; a second tab follows the choice by its event stream.

Needs Debian's ``chromium`` and ``chromium-driver`` (scripts/install-deps.sh installs them)
and Selenium (scripts/build-python.sh). Skipped only when the ``spots-cli`` binary is missing.
``SPOTS_SERVE_URL=http://host:port`` runs it against a server already running instead.
A screenshot of the page is left in ``target/browser/operator.png`` (pass or fail).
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
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

import pytest
import spots
from conftest import REPO, SCENES, cli_binary
from selenium import webdriver
from selenium.common.exceptions import StaleElementReferenceException, WebDriverException
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By
from selenium.webdriver.remote.webdriver import WebDriver

SCENE = SCENES / "category_shelf.json"
SHOTS = REPO / "target" / "browser"
# The scene says "sort by colour" (the red strawberry goes with the red bottles, on the
# middle tier); by category it goes with the banana, on the bottom tier.
INSTRUCTION = "sort by category"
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
        time.sleep(0.1)
    raise AssertionError(f"timed out after {timeout:g} s waiting for {what} (last error: {last})")


@pytest.fixture(scope="module")
def server() -> Iterator[str]:
    """The URL of a fresh ``spots-cli serve`` on a free port (or ``$SPOTS_SERVE_URL``)."""
    given = os.environ.get("SPOTS_SERVE_URL")
    if given:
        yield given.rstrip("/")
        return
    cli = cli_binary()
    if cli is None or not cli.is_file():
        pytest.skip("no spots-cli binary (cargo build --release -p spots-cli, or $SPOTS_CLI)")
    proc = subprocess.Popen(
        [str(cli), "serve", "--addr", "127.0.0.1:0", "--assets", str(REPO / "assets")],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,  # the listening line is on stderr; both are read, in case
        text=True,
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


@pytest.fixture(scope="module")
def browser() -> Iterator[WebDriver]:
    """Headless Chromium (Debian's chromium and chromium-driver), WebGL on SwiftShader."""
    chromium = shutil.which("chromium") or "/usr/bin/chromium"
    driver_path = shutil.which("chromedriver") or "/usr/bin/chromedriver"
    for path in (chromium, driver_path):
        if not os.path.isfile(path):
            pytest.fail(
                f"{path} is missing: run scripts/install-deps.sh (chromium, chromium-driver)"
            )
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for flag in CHROME_FLAGS:
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(driver_path), options=options)
    try:
        yield driver
    finally:
        driver.quit()


def page_state(driver: WebDriver) -> dict[str, Any]:
    """What the page says it shows: ``body``'s data attributes."""
    data: dict[str, Any] = driver.execute_script("return Object.assign({}, document.body.dataset)")
    return data


def canvas_pixels(driver: WebDriver) -> dict[str, float]:
    """The WebGL canvas's pixels (kept: preserveDrawingBuffer), scaled down: how many distinct
    colours (5 bits a channel) and which share of the pixels differ from the commonest."""
    stats: dict[str, float] = driver.execute_script(
        """
        const c = document.querySelector('#view canvas');
        if (!c || !c.width || !c.height) return {colours: 0, busy: 0};
        const w = 200, h = Math.max(1, Math.round(w * c.height / c.width));
        const t = document.createElement('canvas');
        t.width = w; t.height = h;
        const g = t.getContext('2d');
        g.drawImage(c, 0, 0, w, h);
        const d = g.getImageData(0, 0, w, h).data;
        const counts = new Map();
        for (let i = 0; i < d.length; i += 4) {
            const k = ((d[i] >> 3) << 10) | ((d[i + 1] >> 3) << 5) | (d[i + 2] >> 3);
            counts.set(k, (counts.get(k) || 0) + 1);
        }
        const most = Math.max(...counts.values());
        return {colours: counts.size, busy: 1 - most / (w * h)};
        """
    )
    return stats


def rows(driver: WebDriver) -> list[str]:
    """The texts of the list's rows, in order."""
    return [li.text for li in driver.find_elements(By.CSS_SELECTOR, "#poses li[data-index]")]


def screenshot(driver: WebDriver, name: str) -> None:
    SHOTS.mkdir(parents=True, exist_ok=True)
    driver.save_screenshot(str(SHOTS / name))


def test_operator_station(server: str, browser: WebDriver) -> None:
    station = spots.Client(server, timeout=30.0)
    scene = json.loads(SCENE.read_text())
    proposal = station.propose(scene)
    state = proposal.wait(timeout=180.0)
    assert state["status"] == "done", state.get("error")
    result = state["result"]
    n = len(result["candidates"])
    assert n >= 2, f"the category shelf should give several poses, got {n}"
    before = result["reasoning"]["chosen"]

    driver = browser
    passed = False
    try:
        # 1. The page follows the proposal: done, the list, the 3D view.
        driver.get(f"{server}/#id={proposal.id}")
        wait_until(
            "the page to show the result", lambda: page_state(driver).get("status") == "done"
        )
        assert "done" in driver.find_element(By.ID, "status").text
        assert int(page_state(driver)["revision"]) >= state["revision"]
        assert len(rows(driver)) == n
        assert [
            li.get_attribute("data-index")
            for li in driver.find_elements(By.CSS_SELECTOR, "#poses li")
        ] == [str(i) for i in range(n)]
        assert before in rows(driver)[0], rows(driver)[0]
        wait_until("the geometry", lambda: page_state(driver).get("geometry") == "loaded")

        # The view draws the scene: many colours, and more than a sliver of it is not background.
        def drawn() -> dict[str, float] | None:
            p = canvas_pixels(driver)
            return p if p["colours"] >= 24 and p["busy"] > 0.1 else None

        pixels = wait_until("the WebGL canvas to draw", drawn)
        assert pixels["busy"] < 0.99, pixels
        screenshot(driver, "operator-done.png")

        # 2. An instruction typed on the page re-ranks the poses (also for the API).
        first_row = rows(driver)[0]
        revision = int(page_state(driver)["revision"])
        box = driver.find_element(By.ID, "instruction")
        box.clear()
        box.send_keys(INSTRUCTION)
        driver.find_element(By.ID, "apply-instruction").click()
        wait_until(
            "the re-ranked poses",
            lambda: int(page_state(driver)["revision"]) > revision and rows(driver)[0] != first_row,
        )
        latest = proposal.state()
        assert latest["instruction"] == INSTRUCTION
        after = latest["result"]["reasoning"]["chosen"]
        assert after != before, f"{INSTRUCTION!r} should move the strawberry off {before}"
        assert after in rows(driver)[0], rows(driver)[0]
        assert len(rows(driver)) == len(latest["result"]["candidates"])
        assert page_state(driver)["revision"] == str(latest["revision"])

        # 3. A second tab follows the same proposal.
        first_tab = driver.current_window_handle
        first_rows = rows(driver)
        driver.switch_to.new_window("tab")
        second_tab = driver.current_window_handle
        driver.get(f"{server}/#id={proposal.id}")
        wait_until(
            "the second tab", lambda: page_state(driver).get("revision") == str(latest["revision"])
        )
        assert rows(driver) == first_rows
        driver.switch_to.window(first_tab)

        # 4. The robot waits for the choice while the operator clicks the second pose and
        # confirms: the robot gets exactly that pose.
        want = latest["result"]["candidates"][1]
        got: dict[str, Any] = {}

        def robot() -> None:
            try:
                got["choice"] = station.proposal(proposal.id).wait_for_choice(timeout=60.0)
            except Exception as e:
                got["error"] = e

        waiter = threading.Thread(target=robot, daemon=True)
        waiter.start()
        confirm = driver.find_element(By.ID, "confirm")
        assert not confirm.is_enabled(), "nothing is selected yet"
        driver.find_element(By.CSS_SELECTOR, '#poses li[data-index="1"]').click()
        wait_until("the selection", lambda: confirm.is_enabled())
        confirm.click()
        chosen = driver.find_element(By.ID, "chosen")
        wait_until("the choice on the page", lambda: chosen.is_displayed() and chosen.text)
        assert chosen.text == "Chosen: #2"
        assert not confirm.is_enabled(), "a second choice is refused"
        waiter.join(timeout=70.0)
        assert not waiter.is_alive(), "wait_for_choice did not return"
        assert "error" not in got, got.get("error")
        choice = got["choice"]
        assert choice.source == "candidate"
        assert choice.index == 1
        assert list(choice.position) == pytest.approx(want["position"], abs=1e-9)
        assert list(choice.quaternion) == pytest.approx(want["quaternion"], abs=1e-9)
        w, x, y, z = want["quaternion"]
        assert list(choice.quaternion_xyzw) == pytest.approx([x, y, z, w], abs=1e-9)
        # The state says so too, for every watcher.
        assert proposal.state()["choice"]["index"] == 1
        time.sleep(0.5)  # the hover tooltip and the ghost's colour settle
        screenshot(driver, "operator.png")

        driver.switch_to.window(second_tab)
        wait_until(
            "the second tab to show the choice",
            lambda: driver.find_element(By.ID, "chosen").text == "Chosen: #2",
        )
        driver.close()
        driver.switch_to.window(first_tab)
        passed = True
    finally:
        if not passed:
            screenshot(driver, "operator.png")  # what the page showed when it failed
