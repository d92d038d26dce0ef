"""`mwmr.plot` draws every figure type of a run (rendered off-screen)."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import EXAMPLES

import mwmr

pytest.importorskip("matplotlib")


@pytest.fixture(scope="module")
def run() -> mwmr.Run:
    s = mwmr.Scenario.load(EXAMPLES[2])  # rectangles and a formation change
    s.duration = 1.0
    return mwmr.run(s)


@pytest.mark.parametrize(
    "name",
    ["trajectories", "distances", "tracking_errors", "consensus_error", "clearances", "torques", "overview"],
)
def test_every_figure_renders(run: mwmr.Run, name: str, tmp_path: Path) -> None:
    from matplotlib.figure import Figure

    fig = getattr(mwmr.plot, name)(run)
    assert isinstance(fig, Figure)
    assert fig.axes
    out = tmp_path / f"{name}.png"
    fig.savefig(out, dpi=40)
    assert out.stat().st_size > 1000


def test_trajectories_draw_obstacles_and_snapshots(run: mwmr.Run) -> None:
    fig = mwmr.plot.trajectories(run, snapshots=[0.0, 0.5])
    ax = fig.axes[0]
    # two obstacles plus two formation polygons
    assert len(ax.patches) == len(run.obstacles) + 2
    assert len(ax.lines) == 3 * len(run.robot_ids)  # path, target path, start marker


def test_draws_into_given_axes(run: mwmr.Run) -> None:
    from matplotlib.figure import Figure

    fig = Figure()
    ax = fig.add_subplot()
    assert mwmr.plot.distances(run, ax) is fig
