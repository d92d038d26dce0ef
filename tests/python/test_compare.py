"""Comparisons of controllers over seeds equal the command line's."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import pytest
from conftest import EXAMPLES, without_timing

import mwmr


def test_compare_equals_the_command_line(tmp_path: Path, cli: Callable[..., Any]) -> None:
    s = mwmr.Scenario.load(EXAMPLES[0])
    s.duration = 1.0
    file = tmp_path / "s.toml"
    file.write_text(s.to_toml())
    table = mwmr.compare(s, controllers=("pso", "pid"), seeds=2)
    expected = cli("compare", str(file), "--controllers", "pso,pid", "--seeds", "2")
    assert without_timing(table) == without_timing(expected)
    assert table["seeds"] == [s.seed, s.seed + 1]
    assert [c["controller"] for c in table["controllers"]] == ["pso", "pid"]
    # one flat record per run, ready for pandas.DataFrame(table["runs"])
    assert len(table["runs"]) == 4
    assert all(isinstance(row, dict) and "rms_x" in row for row in table["runs"])


def test_compare_takes_explicit_seeds() -> None:
    s = mwmr.Scenario.load(EXAMPLES[0])
    s.duration = 0.5
    table = mwmr.compare(s, controllers="pid", seeds=[5, 9])
    assert table["seeds"] == [5, 9]
    runs = [(row["controller"], row["seed"]) for row in table["runs"]]
    assert runs == [("pid", 5), ("pid", 9)]
    single = mwmr.run(s, controller="pid", seed=9)
    assert table["runs"][1]["rms_x"] == single.summary["rms"]["x"]


def test_bad_compare_arguments() -> None:
    s = mwmr.Scenario.load(EXAMPLES[0])
    with pytest.raises(mwmr.ScenarioError, match="unknown controller"):
        mwmr.compare(s, controllers=["pso", "mpc"])
    with pytest.raises(mwmr.ScenarioError, match="empty"):
        mwmr.compare(s, seeds=[])
    with pytest.raises(ValueError, match="invalid value .-1. for .seeds?."):  # u64, as the CLI
        mwmr.compare(s, seeds=[-1])
    with pytest.raises(TypeError):
        mwmr.compare(s, seeds=["one"])  # type: ignore[list-item]
