"""``--rerun serve``: the web viewer served from a running rig, opened in a real browser
(Debian's headless Chromium driven by Playwright), the served stream read back with Rerun's own
client (``rerun --save``); the Diagnosis tab of a finished cracked ``simulate`` run on screen;
``--rerun spawn`` without a display; a viewer that goes away mid-run.

Every process runs with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and this test run's
``ROS_DOMAIN_ID``; the servers bind to 127.0.0.1. A port found free may be taken before the
server binds it (by any process on the host): a run refused for a port in use is started again
on another pair, and Rerun's own read-back client picks its port itself (``--port auto``). The
waits have generous deadlines; what is judged is the run's own output, not how fast it came.

With ``GEAR_RIG_DOC_SCREENSHOTS=FOLDER`` the browser's screenshots are also written there
(``viewer_web.png``, ``viewer_diagnosis.png``): ``GEAR_RIG_DOC_SCREENSHOTS=docs pytest
test/test_viewer_web.py`` makes the ones of docs/viewer.md.
"""

from __future__ import annotations

import io
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rig_helpers import ROOT, rig_env, start_rig, stop_rig, unique_domain, wait_until

from gear_rig_sim.viewer.modes import listening
from gear_rig_sim.viewer.rrd import read_rrd

CHROMIUM = shutil.which("chromium")
#: Entities the blueprint's views show (gear_rig_sim.viewer.scene, gear_rig_sim.viewer.diagnosis_log).
ENTITIES = (
    "series/accel/t", "series/pressure_angle", "series/mesh_stiffness", "gears/pair/pinion", "gears/pair/gear",
    "spectrum/amplitude", "spectrogram/image", "tsa/average", "indicators/fm4",
)
#: The served live rig: a cracked pinion, its Diagnosis views streamed, the Rig tab shown (a
#: page that takes data all the time redraws all the time: in software rendering the Rig tab
#: keeps up, the Diagnosis tab is shown on a finished run, below).
SERVED_SETTINGS = ("fault.type=crack", "fault.severity=0.5", "viewer.tab=rig")
#: The Diagnosis tab's run: ``simulate`` of a pinion crack stepping from 0 to 50 % halfway through,
#: served, its page opened once the run has finished (the viewer then settles on its last update).
DIAGNOSIS_SETTINGS = (
    "fault.type=crack", "fault.growth=step", "fault.onset=2", "fault.final_severity=0.5", "initial.state=steady",
    "viewer.tab=diagnosis",
)
DIAGNOSIS_DURATION = 4.0
#: The 2D views' background (dark) takes this share of the page at least once the recording shows;
#: the welcome page, an error page and the Diagnosis tab (plots and text on light) are light.
DARK_SHARE = 0.15
#: The spectrogram's floor colour (the low end of its colour map: the 100 columns' image, 4 s
#: filled of 20) takes this share of the Diagnosis tab at least, and none of the other pages.
FLOOR_SHARE = 0.02
#: A page has settled when its frames come at the browser's pace: none of :data:`SETTLE_FRAMES`
#: consecutive frames takes :data:`SETTLE_GAP` ms or more (the viewer has taken in the recording
#: and stopped redrawing; in software rendering its busy frames take seconds).
SETTLE_FRAMES = 10
SETTLE_GAP = 100.0
#: Measures the gaps between the next animation frames, ms (at most 30 s of them).
FRAME_GAPS_JS = """frames => new Promise(done => {
  const gaps = []; let last = performance.now();
  const step = now => {
    gaps.push(now - last); last = now;
    if (gaps.length < frames) requestAnimationFrame(step); else done(gaps);
  };
  requestAnimationFrame(step); setTimeout(() => done(gaps), 30000);
})"""
#: Where the screenshots are also written, when set (see the module's docstring).
DOC_SCREENSHOTS = os.environ.get("GEAR_RIG_DOC_SCREENSHOTS")
#: Deadline of each wait, wall s: generous, reached only by a process that hangs.
DEADLINE = 120.0
#: Starts of a serving run, each on another pair of ports, before the test gives up.
PORT_TRIES = 5

pytestmark = pytest.mark.integration


def free_port_pair() -> int:
    """A port p with p and p + 1 free on 127.0.0.1."""
    for _ in range(200):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = int(s.getsockname()[1])
        if port < 65534 and not listening("127.0.0.1", port) and not listening("127.0.0.1", port + 1):
            return port
    raise RuntimeError("no free pair of ports")


def page_url(log: Path, proc: subprocess.Popen[bytes], timeout: float = DEADLINE) -> str | None:
    """The page's address once the run prints it; ``None`` if the run exits without (the log says why)."""

    def found() -> re.Match[str] | None:
        return re.search(r"open (http://\S+) in a browser", log.read_text(errors="replace"))

    wait_until(lambda: found() is not None, timeout, proc)
    match = found()
    if match is None and proc.poll() is None:
        raise AssertionError("the rig never printed the web viewer's address:\n" + log.read_text(errors="replace"))
    return match.group(1) if match else None


def serving(start: Callable[[int], subprocess.Popen[bytes]], log: Path) -> tuple[subprocess.Popen[bytes], int, str]:
    """``start(port)`` on a free pair of ports until the run serves: (process, port, page URL).
    A run that exits saying a port is in use (taken between the check and the server's bind)
    is started again on another pair."""
    for _ in range(PORT_TRIES):
        port = free_port_pair()
        proc = start(port)
        url = page_url(log, proc)
        if url is not None:
            return proc, port, url
        proc.wait(DEADLINE)
        text = log.read_text(errors="replace")
        assert "in use" in text, text  # any other reason to exit is a failure
    raise AssertionError(f"no pair of ports stayed free in {PORT_TRIES} starts")


def server_pids(port: int) -> list[int]:
    """The ``rerun --serve-web`` processes serving HTTP on ``port``."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                cmdline = (entry / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if b"--serve-web" in cmdline and b"--web-viewer-port" in cmdline and str(port).encode() in cmdline:
                pids.append(int(entry.name))
    return pids


def _pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


def dark_share(png: bytes) -> float:
    """Share of the screenshot's pixels that are dark (all channels below 40)."""
    return float(np.mean(np.all(_pixels(png) < 40, axis=2)))


def floor_share(png: bytes) -> float:
    """Share of the screenshot's pixels in the spectrogram's floor colour (within 12 a channel)."""
    from gear_rig_sim.viewer.diagnosis_log import colour_map

    floor = colour_map(np.zeros(1))[0].astype(int)
    return float(np.mean(np.all(np.abs(_pixels(png) - floor) <= 12, axis=2)))


def open_page(pw: Any, url: str) -> tuple[Any, Any]:
    """Debian's headless Chromium (SwiftShader's software rendering) on ``url``: (browser, page)."""
    browser = pw.chromium.launch(executable_path=CHROMIUM, args=[
        "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist"])
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    page.goto(url, timeout=1000 * DEADLINE)
    return browser, page


def settle(page: Any, deadline: float) -> bool:
    """Wait until the page has settled (:data:`SETTLE_GAP`) or the ``deadline`` (monotonic s) passes."""
    while time.monotonic() < deadline:
        gaps = page.evaluate(FRAME_GAPS_JS, SETTLE_FRAMES)
        if len(gaps) == SETTLE_FRAMES and max(gaps[1:]) < SETTLE_GAP:  # the first gap is the wait for a frame
            return True
    return False


def keep_screenshot(png: bytes, name: str) -> None:
    """Write a screenshot to :data:`DOC_SCREENSHOTS` as ``name``, when set."""
    if DOC_SCREENSHOTS:
        Path(DOC_SCREENSHOTS, name).write_bytes(png)


#: The browser tests need Debian's Chromium, which scripts/test.sh installs where it can (apt, as root).
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="Debian's chromium is not installed and could not be (scripts/test.sh installs it as root)"
)


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    from playwright import sync_api as playwright

    assert CHROMIUM is not None
    folder = tmp_path_factory.mktemp("web")
    log = folder / "rig.log"
    proc, port, url = serving(
        lambda port: start_rig(
            unique_domain(),
            ["--duration", "120", "--rerun", f"serve:{port}", *(a for s in SERVED_SETTINGS for a in ("--set", s))],
            log, backend="dds",
        ),
        log)
    readback = None
    try:
        grpc = f"rerun+http://127.0.0.1:{port + 1}/proxy"
        saved = folder / "served.rrd"
        readback = subprocess.Popen(
            [str(Path(sys.executable).parent / "rerun"), "--save", str(saved), "--bind", "127.0.0.1", "--port",
             "auto", grpc],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
        )
        shot, share, title = b"", 0.0, ""
        with playwright.sync_playwright() as pw:
            browser, page = open_page(pw, url)
            end = time.monotonic() + DEADLINE
            while time.monotonic() < end:  # until the recording is on screen (the welcome page first)
                time.sleep(3.0)
                shot = page.screenshot(timeout=1000 * DEADLINE)
                share = dark_share(shot)
                if share > DARK_SHARE:
                    time.sleep(3.0)
                    shot = page.screenshot(timeout=1000 * DEADLINE)
                    break
            title = page.title()
            browser.close()
        (folder / "viewer_web.png").write_bytes(shot)
        keep_screenshot(shot, "viewer_web.png")
        os.killpg(readback.pid, signal.SIGINT)
        readback.wait(DEADLINE)
        status = stop_rig(proc)
        return {"title": title, "share": share, "floor": floor_share(shot) if shot else 0.0, "status": status,
                "log": log.read_text(errors="replace"), "saved": saved, "port": port, "shot": folder / "viewer_web.png"}
    finally:
        if readback is not None and readback.poll() is None:
            os.killpg(readback.pid, signal.SIGKILL)
        if proc.poll() is None:
            stop_rig(proc, 2.0)


@needs_chromium
def test_a_browser_opens_the_served_viewer_with_the_blueprints_views(served: dict[str, Any]) -> None:
    assert served["title"] == "Rerun Viewer"  # the viewer's page, not an error page
    assert served["share"] > DARK_SHARE, f"the recording never showed (see {served['shot']})"
    assert served["floor"] < FLOOR_SHARE  # the Rig tab, not the Diagnosis tab


@needs_chromium
def test_the_served_stream_delivers_the_rigs_entities(served: dict[str, Any]) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # an .rrd saved by a client that was stopped has no footer
        entities = read_rrd(served["saved"])
    assert set(ENTITIES) <= set(entities), sorted(entities)
    assert len(entities["series/accel/t"]["Scalars:scalars"]) > 100


@needs_chromium
def test_the_rig_stops_on_sigterm_and_the_server_with_it(served: dict[str, Any]) -> None:
    assert served["status"] == 0, served["log"]
    assert not server_pids(served["port"]) and not listening("127.0.0.1", served["port"])
    log = served["log"]
    assert "\x1b[" not in log and "re_grpc" not in log  # no Rust log lines
    assert log.count("Rerun web viewer: open http://127.0.0.1:") == 1


@pytest.fixture(scope="module")
def diagnosis_page(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The served page of a finished cracked ``simulate`` run, screenshot once it has settled."""
    from playwright import sync_api as playwright

    folder = tmp_path_factory.mktemp("diagnosis")
    log = folder / "simulate.log"

    def simulate(port: int) -> subprocess.Popen[bytes]:
        settings = [a for s in DIAGNOSIS_SETTINGS for a in ("--set", s)]
        with log.open("wb") as out:
            return subprocess.Popen(
                [sys.executable, "-m", "gear_rig_sim.cli", "simulate", "--duration", str(DIAGNOSIS_DURATION), "--out",
                 str(folder / "run.mcap"), "--rerun", f"serve:{port}", *settings],
                cwd=ROOT, env=rig_env(unique_domain()), stdout=out, stderr=subprocess.STDOUT, start_new_session=True,
            )

    proc, _, url = serving(simulate, log)
    try:
        assert wait_until(lambda: "until Ctrl-C" in log.read_text(errors="replace"), DEADLINE, proc), \
            log.read_text(errors="replace")  # the run is over: the server holds all of it
        shots: list[bytes] = []
        settled = False
        with playwright.sync_playwright() as pw:
            browser, page = open_page(pw, url)
            end = time.monotonic() + 2 * DEADLINE
            while time.monotonic() < end:  # until the tab shows (the welcome page, then the views fill in)
                settled = settle(page, end)
                shots.append(page.screenshot(timeout=1000 * DEADLINE))
                if settled and floor_share(shots[-1]) > FLOOR_SHARE:
                    break
            title = page.title()
            browser.close()
        (folder / "viewer_diagnosis.png").write_bytes(shots[-1])
        keep_screenshot(shots[-1], "viewer_diagnosis.png")
        os.killpg(proc.pid, signal.SIGINT)
        status = proc.wait(DEADLINE)
        return {"title": title, "settled": settled, "shot": shots[-1], "shots": len(shots), "status": status,
                "path": folder / "viewer_diagnosis.png", "log": log.read_text(errors="replace")}
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)


@needs_chromium
def test_a_browser_shows_the_diagnosis_tab_of_a_cracked_run(diagnosis_page: dict[str, Any]) -> None:
    assert diagnosis_page["status"] == 0, diagnosis_page["log"]
    assert diagnosis_page["title"] == "Rerun Viewer"
    assert diagnosis_page["settled"], f"the page never settled in {diagnosis_page['shots']} screenshots"
    shot = diagnosis_page["shot"]
    # the spectrogram's image is on screen, and the page is not the Rig tab (its 2D views are dark)
    assert floor_share(shot) > FLOOR_SHARE, f"no spectrogram on the page (see {diagnosis_page['path']})"
    assert dark_share(shot) < DARK_SHARE, f"the Rig tab, not the Diagnosis tab (see {diagnosis_page['path']})"


def test_spawn_without_a_display_exits_2_with_one_line() -> None:
    env = {k: v for k, v in rig_env(unique_domain()).items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    done = subprocess.run(
        [sys.executable, "-m", "gear_rig_sim.cli", "run", "--backend", "dds", "--duration", "2", "--rerun", "spawn"],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=DEADLINE, check=False,
    )
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "no display" in lines[0] and "--rerun serve" in lines[0], done.stderr
    assert done.stdout == "" and "\x1b[" not in done.stderr


def test_a_server_that_dies_mid_run_is_reported_once_and_the_rig_runs_to_its_end(tmp_path: Path) -> None:
    log = tmp_path / "rig.log"
    proc, port, _ = serving(
        lambda port: start_rig(unique_domain(), ["--duration", "4", "--rerun", f"serve:{port}", "--record",
                                                 str(tmp_path / "run.mcap")], log, backend="dds"),
        log)
    try:
        # mid-run: the rig paces at most at real time, and its clock starts after the address is
        # printed, so a second later at least three of its four simulated seconds are left
        time.sleep(1.0)
        for pid in server_pids(port):
            os.kill(pid, signal.SIGKILL)
        assert proc.wait(DEADLINE) == 0, log.read_text(errors="replace")  # by itself, at its duration
    finally:
        if proc.poll() is None:
            stop_rig(proc, 2.0)
    text = log.read_text(errors="replace")
    assert text.count("went away; the run and its recording go on without it") == 1, text
    assert "rig stopped at t = 4.000000 s after 200000 samples" in text, text
    assert "\x1b[" not in text and "re_grpc" not in text
    from gear_rig_sim.recording.dataset import load

    assert len(load(tmp_path / "run.mcap")) == 200_000  # 4 s at 50 kHz: the recording went on


def test_simulate_serves_on_after_the_run_until_ctrl_c(tmp_path: Path) -> None:
    log = tmp_path / "simulate.log"

    def simulate(port: int) -> subprocess.Popen[bytes]:
        with log.open("wb") as out:
            return subprocess.Popen(
                [sys.executable, "-m", "gear_rig_sim.cli", "simulate", "--duration", "0.1", "--out",
                 str(tmp_path / "run.mcap"), "--rerun", f"serve:{port}"],
                cwd=ROOT, env=rig_env(unique_domain()), stdout=out, stderr=subprocess.STDOUT, start_new_session=True,
            )

    proc, port, _ = serving(simulate, log)
    try:
        assert wait_until(lambda: "until Ctrl-C" in log.read_text(errors="replace"), DEADLINE, proc), \
            log.read_text(errors="replace")
        assert listening("127.0.0.1", port) and listening("127.0.0.1", port + 1)  # still serving
        os.killpg(proc.pid, signal.SIGINT)
        assert proc.wait(DEADLINE) == 0, log.read_text(errors="replace")
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert not server_pids(port)
    lines = log.read_text(errors="replace").strip().splitlines()
    assert len(lines) == 2 and lines[0].startswith("gear-rig-sim: Rerun web viewer: open http://127.0.0.1:")
    from gear_rig_sim.recording.dataset import load

    assert len(load(tmp_path / "run.mcap")) == 5000
