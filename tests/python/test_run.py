"""Closed-loop runs: the summary equals the command line's, arrays have the documented shapes,
and Ctrl-C stops a run."""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest
from conftest import EXAMPLES, without_timing

import mwmr

SHORT = 2.0  # s: 80 sampling periods, enough for every part of the loop to act


def short(path: Path) -> mwmr.Scenario:
    s = mwmr.Scenario.load(path)
    s.duration = SHORT
    return s


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_summary_equals_the_command_lines(
    path: Path, tmp_path: Path, cli: Callable[..., Any]
) -> None:
    s = short(path)
    file = tmp_path / path.name
    file.write_text(s.to_toml())
    r = mwmr.run(s)
    expected = cli("run", str(file))
    assert set(r.summary) == set(expected)
    # Bit-identical: the same Rust code with the same seed (JSON floats round-trip exactly).
    assert without_timing(r.summary) == without_timing(expected)
    assert r.summary["seed"] == s.seed
    assert r.summary["controller"] == s.controller


def test_seed_and_controller_arguments_match_the_command_line(
    tmp_path: Path, cli: Callable[..., Any]
) -> None:
    s = short(EXAMPLES[0])
    file = tmp_path / "s.toml"
    file.write_text(s.to_toml())
    r = mwmr.run(file, controller="pid", seed=7)
    expected = cli("run", str(file), "--controller", "pid", "--seed", "7")
    assert without_timing(r.summary) == without_timing(expected)
    assert (r.controller, r.seed) == ("pid", 7)


def test_runs_are_reproducible_and_seeds_matter() -> None:
    s = short(EXAMPLES[0])
    a, b, c = mwmr.run(s, seed=3), mwmr.run(s, seed=3), mwmr.run(s, seed=4)
    np.testing.assert_array_equal(a.poses, b.poses)
    assert not np.array_equal(a.poses, c.poses)


def test_thread_count_changes_nothing_and_bad_counts_raise() -> None:
    s = short(EXAMPLES[1])
    one, two = mwmr.run(s, threads=1), mwmr.run(s, threads=2)
    np.testing.assert_array_equal(one.poses, two.poses)
    np.testing.assert_array_equal(one.torques, two.torques)
    assert without_timing(one.summary) == without_timing(two.summary)
    table = mwmr.compare(s, controllers="pid", seeds=1, threads=1)
    assert table["runs"][0]["controller"] == "pid"
    for bad in (0, 5000):
        with pytest.raises(ValueError, match="threads"):
            mwmr.run(s, threads=bad)
    with pytest.raises(OverflowError, match="threads"):
        mwmr.run(s, threads=-1)
    with pytest.raises(TypeError, match="threads"):
        mwmr.run(s, threads="2")  # type: ignore[arg-type]


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_arrays_have_the_documented_shapes(path: Path) -> None:
    s = short(path)
    r = mwmr.run(s)
    n, m = s.steps, len(s.robots)
    shapes = {
        "time": (n + 1,),
        "poses": (n + 1, m, 3),
        "wheel_speeds": (n + 1, m, 4),
        "torques": (n, m, 4),
        "desired_poses": (n + 1, m, 3),
        "errors": (n + 1, m, 3),
        "velocities": (n + 1, m, 3),
        "nearest": (n + 1, m),
        "close_pairs": (n + 1,),
        "clearances": (n + 1, m),
        "consensus_error": (n + 1,),
        "solve_time_us": (n, m),
        "message_age": (n, m),
    }
    for name, shape in shapes.items():
        a = getattr(r, name)
        assert isinstance(a, np.ndarray), name
        assert a.dtype == np.float64, name
        assert a.shape == shape, name
    assert r.steps == n
    assert r.robot_ids == [robot["id"] for robot in s.robots]
    assert r.obstacles == s.obstacles
    assert r.scenario == s
    # Independent facts: t_k = k t_s; the initial poses are the scenario's; the distances are
    # those of the recorded positions.
    np.testing.assert_allclose(r.time, np.arange(n + 1) * s.robot.sample_time, rtol=1e-12)
    for i, robot in enumerate(s.robots):
        np.testing.assert_allclose(r.poses[0, i, :2], robot["position"])
        assert r.poses[0, i, 2] == pytest.approx(robot["heading"])
    # Brute force over every pair: the nearest within R_det and the close pairs.
    diff = r.poses[:, :, None, :2] - r.poses[:, None, :, :2]
    d = np.linalg.norm(diff, axis=-1)
    d[:, np.arange(m), np.arange(m)] = np.inf
    d[d > s.dmpc.detection_range] = np.inf
    np.testing.assert_allclose(r.nearest, d.min(axis=2), rtol=1e-12, atol=1e-12)
    upper = np.triu(d < s.dmpc.r_coll, k=1).sum(axis=(1, 2))
    np.testing.assert_array_equal(r.close_pairs, upper)
    assert r.summary["min_robot_distance"] == pytest.approx(r.nearest.min())
    limit = s.robot.torque_max
    assert np.all(np.abs(r.torques) <= limit + 1e-12)
    # The paper's network: every message read is one step old (0: nothing heard).
    assert np.isin(r.message_age, [0.0, 1.0]).all()
    assert r.summary["failures"] == []


def test_a_crash_is_named_in_the_summary_and_the_robot_stops_pushing() -> None:
    root = Path(__file__).resolve().parents[2]
    s = mwmr.Scenario.load(root / "scenarios" / "faults" / "example1-crash.toml")
    s.duration = 5.0
    assert s.failures == [{"robot": 1, "time": 4.0, "kind": "crash"}]
    s.sensing.position_noise = 0.005
    s.sensing.pose_filter_time = 0.25
    r = mwmr.run(s, controller="pid")
    assert r.summary["failures"] == [{"robot": 1, "step": 160, "time": 4.0, "kind": "crash"}]
    # Motors off from step 160: the leader's applied torque is zero, the others' is not.
    assert np.all(r.torques[160:, 0] == 0.0)
    assert np.any(r.torques[160:, 1:] != 0.0)
    assert r.summary["safety_violations"] == 0
    with pytest.raises(ValueError, match=r"sensing\.pose_filter_time"):
        s.sensing.pose_filter_time = -1.0
        s.validate()
    s.sensing.pose_filter_time = 0.25
    with pytest.raises(ValueError, match=r"failures\[0\]\.robot"):
        s.set("failures", [{"robot": 99, "time": 1.0, "kind": "stop"}])
        s.validate()


def test_errors_and_velocities_are_derived_from_the_poses_and_wheels() -> None:
    s = short(EXAMPLES[0])
    r = mwmr.run(s)
    # The error is pose − desired with the heading difference wrapped to (−π, π].
    diff = r.poses - r.desired_poses
    np.testing.assert_allclose(r.errors[:, :, :2], diff[:, :, :2], rtol=0, atol=1e-12)
    theta = r.errors[:, :, 2]
    assert np.all((theta > -np.pi) & (theta <= np.pi))
    np.testing.assert_allclose(np.cos(theta), np.cos(diff[:, :, 2]), atol=1e-12)
    np.testing.assert_allclose(np.sin(theta), np.sin(diff[:, :, 2]), atol=1e-12)
    # (52): the summary's RMS is that of the recorded errors over robots and samples.
    rms = np.sqrt(np.mean(r.errors**2, axis=(0, 1)))
    assert r.summary["rms"]["x"] == pytest.approx(rms[0], rel=1e-9)
    assert r.summary["rms"]["theta"] == pytest.approx(rms[2], rel=1e-9)
    # (1): world velocities from the wheel speeds through the nominal model.
    model = mwmr.RobotModel(s.robot.to_dict())
    for k in (0, r.steps // 2, r.steps):
        for i in range(len(r.robot_ids)):
            v = model.world_velocity(r.poses[k, i, 2], r.wheel_speeds[k, i])
            np.testing.assert_allclose(r.velocities[k, i], v, rtol=1e-12, atol=1e-12)


def test_the_summary_carries_the_scenarios_warnings() -> None:
    s = short(EXAMPLES[0])
    assert r_warnings(s) == s.validate()
    s.dmpc.detection_range = 0.8  # the robots then cannot all hear the leader: a warning
    warnings = s.validate()
    assert any("Assumption 2" in w for w in warnings), warnings
    assert r_warnings(s) == warnings


def r_warnings(s: mwmr.Scenario) -> list[str]:
    return list(mwmr.run(s).summary["warnings"])


def test_progress_is_reported() -> None:
    calls: list[tuple[int, int]] = []
    s = short(EXAMPLES[0])
    mwmr.run(s, progress=lambda done, total: calls.append((done, total)))
    assert calls[-1] == (s.steps, s.steps)
    assert all(total == s.steps for _, total in calls)


def test_an_exception_in_progress_stops_the_run() -> None:
    def fail(done: int, total: int) -> None:
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        mwmr.run(short(EXAMPLES[0]), progress=fail)


def test_an_unknown_controller_is_a_scenario_error() -> None:
    with pytest.raises(mwmr.ScenarioError, match="unknown controller"):
        mwmr.run(short(EXAMPLES[0]), controller="lqr")
    with pytest.raises(ValueError, match="invalid value .-1. for .seeds?."):  # u64, as the CLI
        mwmr.run(short(EXAMPLES[0]), seed=-1)
    with pytest.raises(TypeError):
        mwmr.run(short(EXAMPLES[0]), seed="one")  # type: ignore[arg-type]


def test_ctrl_c_stops_a_long_run_with_keyboard_interrupt() -> None:
    s = mwmr.Scenario.load(EXAMPLES[0])
    s.duration = 600.0  # far longer than the test: the run must be stopped to end
    # Python's own Ctrl-C handler, whatever this process inherited (a shell's background job
    # starts with SIGINT ignored, and Python then installs none).
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.5, os.kill, args=(os.getpid(), signal.SIGINT))
    start = time.monotonic()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            mwmr.run(s)
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert time.monotonic() - start < 30.0


def test_the_gil_is_released_during_a_run() -> None:
    # A Python thread keeps running while a run is in progress on the main thread; without
    # the GIL released it would not run at all until the run ends.
    ticks = 0
    stop = threading.Event()

    def count() -> None:
        nonlocal ticks
        while not stop.is_set():
            ticks += 1
            time.sleep(0.001)

    s = mwmr.Scenario.load(EXAMPLES[0])
    s.duration = 4.0
    worker = threading.Thread(target=count)
    worker.start()
    try:
        time.sleep(0.01)
        before = ticks
        mwmr.run(s)
        during = ticks - before
    finally:
        stop.set()
        worker.join()
    assert during >= 10
