"""Shared fixtures of the Python tests: the repository's paths and the command-line simulator."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path
from typing import Any, Callable

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"
EXAMPLES = sorted(SCENARIOS.glob("example*.toml"))

#: Summary keys that measure time and so differ between any two runs.
TIMING_KEYS = frozenset({"solve_time_us", "wall_time_s", "solve_time_mean_us"})


def _cli_binary() -> Path | None:
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    for profile in ("debug", "release"):
        exe = target / profile / "mwmr-sim"
        if exe.is_file():
            return exe
    return None


@pytest.fixture(scope="session")
def cli_exe() -> Path:
    """The built ``mwmr-sim`` binary (skips when it is not built)."""
    exe = _cli_binary()
    if exe is None:
        pytest.skip("mwmr-sim is not built")
    return exe


@pytest.fixture(scope="session")
def cli() -> Callable[..., Any]:
    """Runs ``mwmr-sim ARGS --json`` and returns the parsed JSON. Uses the built binary, or
    builds it with cargo when it is missing (skips if there is no cargo either)."""
    exe = _cli_binary()
    if exe is None:
        if shutil.which("cargo") is None:
            pytest.skip("mwmr-sim is not built and cargo is not available")
        subprocess.run(
            ["cargo", "build", "-q", "--workspace", "--bins"], cwd=ROOT, check=True
        )
        exe = _cli_binary()
        assert exe is not None, "cargo build did not produce mwmr-sim"

    def call(*args: str) -> Any:
        done = subprocess.run(
            [str(exe), *args, "--json", "--quiet"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert done.returncode == 0, done.stderr
        return json.loads(done.stdout)

    return call


def without_timing(value: Any) -> Any:
    """``value`` (a JSON tree) without its timing entries, at any depth."""
    if isinstance(value, dict):
        return {k: without_timing(v) for k, v in value.items() if k not in TIMING_KEYS}
    if isinstance(value, list):
        return [without_timing(v) for v in value]
    return value
