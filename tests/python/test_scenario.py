"""Scenarios: loading, reading and changing settings, and the errors of bad input."""

from __future__ import annotations

import copy
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import EXAMPLES, SCENARIOS

import mwmr

MINIMAL = """
name = "pair"
duration = 1.0
[[robots]]
id = 1
position = [0.0, 0.0]
heading = 0.0
leader = true
[[robots]]
id = 2
position = [0.0, 1.0]
heading = 0.0
[formation]
offsets = [[0.0, 0.5], [0.0, -0.5]]
[reference]
type = "line"
start = [0.0, 0.5]
velocity = [0.2, 0.0]
heading = 0.0
"""


def test_the_examples_exist() -> None:
    assert [p.name for p in EXAMPLES] == ["example1.toml", "example2.toml", "example3.toml"]


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_load_reads_the_file(path: object) -> None:
    s = mwmr.Scenario.load(path)  # type: ignore[arg-type]
    assert s.name == path.stem  # type: ignore[attr-defined]
    assert isinstance(s.validate(), list)
    assert s.steps == round(s.duration / s.robot.sample_time)


def test_to_toml_reads_back_to_an_equal_scenario() -> None:
    s = mwmr.Scenario.load(SCENARIOS / "example3.toml")
    again = mwmr.Scenario.from_toml(s.to_toml())
    assert again == s
    assert mwmr.Scenario.from_dict(s.to_dict()) == s


def test_unnamed_settings_take_the_papers_values() -> None:
    s = mwmr.Scenario.from_toml(MINIMAL)
    # §4: N_p = 7, Nc_max = 5, K_coll = K_obs = 1e7; Table 1: t_s = 0.025 s. M_pop is ours:
    # 10 where the paper has 50 (the paper preset's).
    assert s.dmpc.horizon == 7
    assert s.pso.particles == 10
    assert s.pso.iterations == 5
    assert s.dmpc.k_coll == pytest.approx(1e7)
    assert s.robot.sample_time == pytest.approx(0.025)
    assert s.get("robots[1].position") == [0.0, 1.0]


def test_settings_are_set_as_attributes_and_by_path() -> None:
    s = mwmr.Scenario.from_toml(MINIMAL)
    s.pso.particles = 30
    s.set("dmpc.horizon", 5)
    s.duration = 2.0
    s.seed = 9
    s.controller = "pid"
    s.name = "renamed"
    s.update({"robots[0].position": [0.1, 0.0], "pso.iterations": 3})
    assert (s.pso.particles, s.get("dmpc.horizon"), s.pso["iterations"]) == (30, 5, 3)
    assert (s.duration, s.seed, s.controller, s.name) == (2.0, 9, "pid", "renamed")
    assert s.steps == 80
    assert s.robots[0]["position"] == [0.1, 0.0]
    assert "particles" in dir(s.pso)
    assert s.pso.to_dict()["particles"] == 30
    # the change survives a round trip through TOML
    assert mwmr.Scenario.from_toml(s.to_toml()).pso.particles == 30


def test_copies_are_independent() -> None:
    s = mwmr.Scenario.from_toml(MINIMAL)
    for c in (s.copy(), copy.copy(s), copy.deepcopy(s)):
        c.pso.particles = 7
        assert s.pso.particles == 10


def test_a_rejected_change_names_the_field_and_changes_nothing() -> None:
    s = mwmr.Scenario.from_toml(MINIMAL)
    with pytest.raises(mwmr.ScenarioError, match=r"pso\.particles") as info:
        s.pso.particles = 0
    assert isinstance(info.value, ValueError)
    assert isinstance(info.value, mwmr.MwmrError)
    assert s.pso.particles == 10
    with pytest.raises(mwmr.ScenarioError, match=r"dmpc\.nonsense"):
        s.dmpc.nonsense = 1
    with pytest.raises(mwmr.ScenarioError, match="duration"):
        s.duration = -1.0
    with pytest.raises(TypeError, match=r"pso\.particles"):
        s.pso.particles = "many"
    with pytest.raises(TypeError, match="duration"):
        s.duration = "long"  # type: ignore[assignment]
    with pytest.raises(KeyError):
        s.get("no.such.setting")
    with pytest.raises(AttributeError):
        _ = s.no_such_section
    assert s == mwmr.Scenario.from_toml(MINIMAL)


def test_bad_toml_raises_scenario_error_naming_the_field() -> None:
    bad = MINIMAL.replace("duration = 1.0", 'duration = "soon"')
    with pytest.raises(mwmr.ScenarioError, match="duration") as info:
        mwmr.Scenario.from_toml(bad, origin="bad.toml")
    assert isinstance(info.value, ValueError)
    assert str(info.value).startswith("bad.toml:")
    with pytest.raises(mwmr.ScenarioError, match="horizon"):
        mwmr.Scenario.from_toml(MINIMAL + "\n[dmpc]\nhorizon = 0\n")
    with pytest.raises(mwmr.ScenarioError):
        mwmr.Scenario.from_toml("this is [ not toml")


def test_a_missing_file_raises_scenario_error(tmp_path: object) -> None:
    with pytest.raises(mwmr.ScenarioError, match="cannot read"):
        mwmr.Scenario.load(f"{tmp_path}/missing.toml")


def test_wrong_argument_types_raise_type_error() -> None:
    with pytest.raises(TypeError):
        mwmr.Scenario.from_toml(42)  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        mwmr.Scenario.load(3.5)  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        mwmr.run(42)  # type: ignore[arg-type]


def test_obstacles_are_exposed() -> None:
    s = mwmr.Scenario.load(SCENARIOS / "example1.toml")
    assert len(s.obstacles) == 2
    assert all(o["shape"] in ("circle", "rectangle") for o in s.obstacles)
    assert "center" in s.obstacles[0]


def test_generate_matches_the_command_line(tmp_path: Path, cli_exe: Path) -> None:
    s = mwmr.Scenario.generate(formation="wedge", robots=7, spacing=1.5, offset=0.2, seed=3)
    assert len(s.robots) == 7
    assert s.robots[0]["leader"] is True
    # The same options through mwmr-sim generate give the same scenario.
    out = tmp_path / "wedge.toml"
    subprocess.run(
        [str(cli_exe), "generate", "--formation", "wedge", "--robots", "7", "--spacing", "1.5",
         "--offset", "0.2", "--seed", "3", "--out", str(out)],
        check=True,
    )
    assert mwmr.Scenario.load(out) == s
    # Offsets are centred and one spacing apart along each arm.
    offsets = np.asarray(s.formation.offsets)
    np.testing.assert_allclose(offsets.mean(axis=0), [0.0, 0.0], atol=1e-12)
    assert np.linalg.norm(offsets[1] - offsets[3]) == pytest.approx(1.5)


def test_generate_rejects_bad_options_naming_them() -> None:
    with pytest.raises(mwmr.ScenarioError, match="spacing"):
        mwmr.Scenario.generate(spacing=0.1)
    with pytest.raises(mwmr.ScenarioError, match="formation|variant"):
        mwmr.Scenario.generate(formation="hexagon")
    with pytest.raises(TypeError, match="robot"):
        mwmr.Scenario.generate(robot=4)
    assert mwmr.Scenario.generate(start="moving").robots[0]["velocity"] != [0.0, 0.0]


def test_the_paper_preset_applies_its_values_and_later_changes_win() -> None:
    s = mwmr.Scenario.load(EXAMPLES[0])
    assert s.preset is None
    assert s.dmpc.reference_relay_gain == 10.0
    s.preset = "paper"
    assert s.preset == "paper"
    assert s.dmpc.leader_gain == 1.0
    assert s.dmpc.reference_relay_gain == 0.0
    assert s.dmpc.neighbour_heading == "trajectory"
    assert s.compensator.k1 == [-1000.0, -1000.0, -1000.0]
    assert (s.pso.particles, s.dmpc.pso_refine_steps) == (50, 0)
    t = mwmr.Scenario.load(EXAMPLES[0])
    t.update({"preset": "paper", "dmpc.leader_gain": 3.0})
    assert t.dmpc.leader_gain == 3.0
    assert t.dmpc.safety_margin == 0.0
    # It reads back the same from TOML.
    assert mwmr.Scenario.from_toml(s.to_toml(), "p.toml") == s
    with pytest.raises(mwmr.ScenarioError, match="preset"):
        s.preset = "papr"
