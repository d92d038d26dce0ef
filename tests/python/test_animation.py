"""The animation page in a real browser (Debian's chromium, driven by playwright): no console
error, the player puts each robot where the run's data says, its statistics equal the run's
summary, its keys work, and a screenshot of the last frame of each page is kept in
``target/test-output/animation/`` (``MWMR_TEST_OUTPUT`` overrides the folder).

``scripts/check`` installs chromium (``scripts/install-chromium``) and playwright, and sets
``MWMR_REQUIRE_BROWSER=1`` so that a missing browser fails instead of skipping."""

from __future__ import annotations

import html
import math
import os
import re
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from conftest import EXAMPLES, ROOT

import mwmr

OUT = Path(os.environ.get("MWMR_TEST_OUTPUT", ROOT / "target" / "test-output" / "animation"))
REQUIRED = os.environ.get("MWMR_REQUIRE_BROWSER") == "1"

#: Frames are every `round(0.05 / t_s)` samples (0.05 s by default).
FRAME_INTERVAL = 0.05
#: The page stores positions as float32: a few micrometres at these distances.
F32_M = 1e-4
#: Between frames the player interpolates linearly; against the nearest recorded sample that
#: is within this (robots move < 1 m/s: at most a couple of centimetres over a frame).
BETWEEN_FRAMES_M = 0.02
#: Where the page says it drew a robot against the run's data mapped by its view, in pixels.
PIXELS = 0.5


def _need(what: str) -> None:
    if REQUIRED:
        pytest.fail(f"{what} (MWMR_REQUIRE_BROWSER=1)")
    pytest.skip(what)


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    exe = shutil.which("chromium")
    if exe is None:
        _need("chromium is not installed (scripts/install-chromium installs it)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _need("playwright is not installed (pip install playwright)")
    args = ["--no-sandbox"] if hasattr(os, "geteuid") and os.geteuid() == 0 else []
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, args=args)
        yield b
        b.close()


class Page:
    """One animation page open in the browser, with its console errors collected."""

    def __init__(self, browser: Any, file: Path) -> None:
        self.errors: list[str] = []
        self.page = browser.new_page(viewport={"width": 1100, "height": 860})
        self.page.on(
            "console",
            lambda m: self.errors.append(m.text) if m.type == "error" else None,
        )
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.goto(file.resolve().as_uri())
        self.page.wait_for_function("window.mwmrPlayer !== undefined")

    def js(self, expression: str, arg: Any = None) -> Any:
        return self.page.evaluate(expression, arg)

    def close(self) -> None:
        self.page.close()


def _frame_samples(samples: int, stride: int) -> list[int]:
    ks = list(range(0, samples, stride))
    if ks[-1] != samples - 1:
        ks.append(samples - 1)
    return ks


def _check_page(browser: Any, run: mwmr.Run, name: str, tmp_path: Path) -> Page:
    """The checks every page passes; returns the page for more."""
    file = run.to_html(tmp_path / f"{name}.html")
    page = Page(browser, Path(file))
    t_s = run.scenario.robot.sample_time
    stride = max(1, round(FRAME_INTERVAL / t_s))
    samples = len(run.time)
    m = len(run.robot_ids)
    expected = _frame_samples(samples, stride)
    assert page.js("mwmrPlayer.frameSamples()") == expected
    assert page.js("mwmrPlayer.robots") == m
    assert page.js("mwmrPlayer.ids()") == run.robot_ids

    # At a frame: each robot where the run put it, drawn there, in its own colour.
    k = expected[len(expected) // 2]
    shown = page.js("t => mwmrPlayer.seek(t)", float(run.time[k]))
    assert shown == pytest.approx(run.time[k], abs=1e-9)
    for i in sorted({0, m // 2, m - 1}):
        s = page.js("i => mwmrPlayer.state(i)", i)
        x, y, theta = run.poses[k, i]
        assert (s["x"], s["y"]) == pytest.approx((x, y), abs=F32_M), (name, i)
        assert math.remainder(s["theta"] - theta, 2 * math.pi) == pytest.approx(0, abs=F32_M)
        assert s["slot"] == pytest.approx(run.desired_poses[k, i, :2], abs=F32_M)
        expected_px = page.js("p => mwmrPlayer.worldToScreen(p[0], p[1])", [float(x), float(y)])
        drawn = page.js("i => mwmrPlayer.robotScreenPosition(i)", i)
        assert drawn["x"] == pytest.approx(expected_px["x"], abs=PIXELS)
        assert drawn["y"] == pytest.approx(expected_px["y"], abs=PIXELS)
    # The last robot is drawn over every other: its centre pixel is its colour.
    last = m - 1
    centre = page.js(
        "p => mwmrPlayer.worldToScreen(p[0], p[1])",
        [float(run.poses[k, last, 0]), float(run.poses[k, last, 1])],
    )
    pixel = page.js("p => mwmrPlayer.pixel(p.x, p.y)", centre)
    assert pixel == [*page.js("i => mwmrPlayer.robotColour(i)", last), 255], name

    # Between two frames: within the interpolation tolerance of the nearest sample.
    if len(expected) > 2:
        t = float(run.time[k]) + 0.4 * stride * t_s
        page.js("t => mwmrPlayer.seek(t)", t)
        nearest = int(round(t / t_s))
        s = page.js("i => mwmrPlayer.state(i)", last)
        assert (s["x"], s["y"]) == pytest.approx(
            tuple(run.poses[nearest, last, :2]), abs=BETWEEN_FRAMES_M
        )

    # The last frame: the statistics are the summary's.
    page.js("mwmrPlayer.seek(1e9)")
    assert page.js("mwmrPlayer.time()") == pytest.approx(run.time[-1], abs=1e-6)
    st = page.js("mwmrPlayer.stats()")
    rms = run.summary["rms"]
    # Stored as float64, summed in the run's order: the summary's values exactly.
    assert st["rms"] == rms
    if run.summary["min_robot_distance"] is None:
        assert st["minDistanceSoFar"] is None
    else:
        assert st["minDistanceSoFar"] == run.summary["min_robot_distance"]
        assert st["minDistance"] == float(run.nearest[-1].min())
    assert st["violations"] == run.summary["safety_violations"]

    OUT.mkdir(parents=True, exist_ok=True)
    page.page.screenshot(path=str(OUT / f"{name}.png"), full_page=True)
    assert page.errors == [], page.errors
    return page


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_examples_are_drawn_where_the_run_puts_them(
    browser: Any, path: Path, tmp_path: Path
) -> None:
    s = mwmr.Scenario.load(path)
    s.duration = 4.0
    page = _check_page(browser, mwmr.run(s), path.stem, tmp_path)
    page.close()


def test_a_thousand_robots(browser: Any, tmp_path: Path) -> None:
    s = mwmr.Scenario.generate(
        formation="grid", robots=1000, spacing=1.5, reference="line", duration=1.0, seed=3
    )
    page = _check_page(browser, mwmr.run(s, controller="pid"), "grid1000", tmp_path)
    page.js("mwmrPlayer.show('links', true)")
    assert page.errors == [], page.errors
    page.close()


def _close_pair() -> mwmr.Scenario:
    """Two robots 0.3 m apart, closer than R_coll (0.45 m) from the start."""
    s = mwmr.Scenario.load(EXAMPLES[0])
    s.update(
        {
            "duration": 0.5,
            "obstacles": [],
            "robots": [
                {"id": 1, "position": [0.0, 0.0], "heading": 0.0, "leader": True},
                {"id": 2, "position": [0.3, 0.0], "heading": 0.0},
            ],
            "formation": {"offsets": [[-0.15, 0.0], [0.15, 0.0]]},
            "reference": {"type": "line", "start": [0.0, 0.0], "velocity": [0.1, 0.0], "heading": 0.0},
        }
    )
    return s


def test_rings_turn_red_on_a_violation_and_keys_play_and_step(
    browser: Any, tmp_path: Path
) -> None:
    run = mwmr.run(_close_pair(), controller="pid")
    assert run.nearest[0, 0] < run.scenario.dmpc.r_coll
    page = _check_page(browser, run, "violation", tmp_path)
    page.js("mwmrPlayer.seek(0)")
    assert page.js("mwmrPlayer.state(0)")["violation"]
    # The ring of robot 1 (radius R_coll / 2) on the side away from robot 2 is red.
    x, y = run.poses[0, 0, :2]
    r = run.scenario.dmpc.r_coll / 2
    p = page.js("p => mwmrPlayer.worldToScreen(p[0], p[1])", [float(x - r), float(y)])
    red = page.js("p => mwmrPlayer.pixel(p.x, p.y)", p)
    assert red[0] > 150 and red[1] < 110 and red[2] < 110, red

    # Keys: space plays and pauses, the arrows step one frame.
    page.page.click("#mwmr-canvas")
    page.page.keyboard.press("Space")
    assert page.js("mwmrPlayer.isPlaying()")
    page.page.keyboard.press("Space")
    assert not page.js("mwmrPlayer.isPlaying()")
    # After a click on the play button, space pauses (it does not press the button again).
    page.page.click("#mwmr-play")
    assert page.js("mwmrPlayer.isPlaying()")
    page.page.keyboard.press("Space")
    assert not page.js("mwmrPlayer.isPlaying()")
    page.js("mwmrPlayer.seek(0)")
    page.page.keyboard.press("ArrowRight")
    times = page.js("mwmrPlayer.frameTimes()")
    assert page.js("mwmrPlayer.time()") == pytest.approx(times[1])
    page.page.keyboard.press("End")
    assert page.js("mwmrPlayer.time()") == pytest.approx(times[-1])
    page.page.keyboard.press("ArrowLeft")
    assert page.js("mwmrPlayer.time()") == pytest.approx(times[-2])
    assert page.errors == [], page.errors
    page.close()


def test_the_page_needs_no_network_and_jupyter_shows_the_same_page(tmp_path: Path) -> None:
    s = mwmr.Scenario.load(EXAMPLES[0])
    s.duration = 0.5
    run = mwmr.run(s, controller="pid")
    text = Path(run.to_html(tmp_path / "a.html")).read_text(encoding="utf-8")
    assert text.startswith("<!DOCTYPE html>")
    # Nothing is fetched: no external script, style, image or font.
    assert re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", text) is None
    assert "http://" not in text and "https://" not in text
    frame = run._repr_html_()
    m = re.fullmatch(r'<iframe srcdoc="([^"]*)".*></iframe>', frame, flags=re.S)
    assert m is not None
    assert html.unescape(m.group(1)) == text


def test_the_cli_writes_the_same_page(tmp_path: Path, cli_exe: Path) -> None:
    import subprocess

    s = mwmr.Scenario.load(EXAMPLES[0])
    s.duration = 0.5
    file = tmp_path / "s.toml"
    file.write_text(s.to_toml())
    done = subprocess.run(
        [str(cli_exe), "run", str(file), "--controller", "pid", "--quiet", "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    from_cli = (tmp_path / "out" / "animation.html").read_text(encoding="utf-8")
    from_python = Path(mwmr.run(s, controller="pid").to_html(tmp_path / "p.html")).read_text(
        encoding="utf-8"
    )
    assert from_cli == from_python
