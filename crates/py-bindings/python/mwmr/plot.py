"""Figures of a :class:`mwmr.Run`, the paper's figure types (§4, Figures 5–16).

Needs matplotlib (``pip install mwmr[plot]``). Each function draws into ``ax`` (or ``axes``)
when given and otherwise makes a new :class:`matplotlib.figure.Figure` (without pyplot, so no
global state and no GUI backend is involved; Jupyter shows a returned figure as is). Every
function returns the figure it drew on.

- :func:`trajectories` — paths of the robots and of their targets, obstacles with the safety
  margin, and formation snapshots (Figures 5, 10, 14).
- :func:`distances` — each robot's distance to its nearest neighbour against the safe distance
  (Figures 7, 12).
- :func:`tracking_errors` — ``x``, ``y``, ``θ`` errors of each robot (Figures 6, 11, 15).
- :func:`consensus_error` — the position consensus error (53) (Figures 8, 13, 16).
- :func:`clearances` — each robot's clearance to the nearest obstacle surface.
- :func:`torques` — the applied wheel torques.
- :func:`overview` — all of the above on one figure.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from mwmr._mwmr import Run

__all__ = [
    "clearances",
    "consensus_error",
    "distances",
    "overview",
    "torques",
    "tracking_errors",
    "trajectories",
]


def _axes(ax: Axes | None, **figure_kw: Any) -> tuple[Figure, Axes]:
    if ax is not None:
        fig = ax.get_figure()
        assert fig is not None
        return fig, ax  # type: ignore[return-value]
    fig = Figure(**figure_kw)
    return fig, fig.add_subplot()


def _label(run: Run, i: int) -> str:
    return f"MWMR-{run.robot_ids[i]}"


def _setting(run: Run, path: str, default: float) -> float:
    try:
        return float(run.scenario.get(path))
    except (KeyError, TypeError, ValueError):
        return default


def _obstacle_patches(obstacle: dict[str, Any], margin: float) -> list[Any]:
    cx, cy = obstacle["center"]
    if obstacle["shape"] == "circle":
        r = float(obstacle["radius"])
        body = Circle((cx, cy), r, facecolor="0.6", edgecolor="0.2")
        safe = Circle((cx, cy), r + margin, fill=False, linestyle=":", edgecolor="0.3")
        return [body, safe]
    half_l, half_w = 0.5 * float(obstacle["length"]), 0.5 * float(obstacle["width"])
    angle = float(obstacle.get("angle", 0.0))
    c, s = math.cos(angle), math.sin(angle)
    corners = [(-half_l, -half_w), (half_l, -half_w), (half_l, half_w), (-half_l, half_w)]
    world = [(cx + c * x - s * y, cy + s * x + c * y) for x, y in corners]
    return [Polygon(world, closed=True, facecolor="0.6", edgecolor="0.2")]


def trajectories(
    run: Run,
    ax: Axes | None = None,
    *,
    snapshots: int | Sequence[float] = 5,
    desired: bool = True,
) -> Figure:
    """Paths of every robot (solid) and of its target ``x_r + h_i`` (dashed), the obstacles
    (grey, dotted: the safety margin ``R_obs``) and the formation at ``snapshots`` (a count of
    evenly spaced instants, or a list of times in s) drawn as polygons through the robots."""
    fig, ax = _axes(ax, figsize=(6.5, 6.0))
    margin = _setting(run, "dmpc.r_obs", 0.0)
    for obstacle in run.obstacles:
        for patch in _obstacle_patches(obstacle, margin):
            ax.add_patch(patch)
    robots = len(run.robot_ids)
    for i in range(robots):
        (line,) = ax.plot(run.poses[:, i, 0], run.poses[:, i, 1], label=_label(run, i))
        if desired:
            ax.plot(
                run.desired_poses[:, i, 0],
                run.desired_poses[:, i, 1],
                linestyle="--",
                linewidth=0.8,
                color=line.get_color(),
            )
        ax.plot(run.poses[0, i, 0], run.poses[0, i, 1], marker="o", color=line.get_color())
    samples = len(run.time)
    if isinstance(snapshots, int):
        picks = np.linspace(0, samples - 1, max(snapshots, 0)).round().astype(int)
    else:
        picks = np.searchsorted(run.time, np.asarray(snapshots, dtype=float)).clip(0, samples - 1)
    if robots > 1:
        for k in picks:
            xy = run.poses[k, :, :2]
            ax.add_patch(Polygon(xy, closed=True, fill=False, edgecolor="k", linewidth=0.8))
            ax.annotate(f"{run.time[k]:.1f} s", xy.mean(axis=0), fontsize=7, ha="center")
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{run.scenario.name}: trajectories ({run.controller})")
    ax.legend(fontsize=8)
    return fig


def distances(run: Run, ax: Axes | None = None) -> Figure:
    """Each robot's distance to its nearest neighbour over time, with the safe distance
    ``R_coll``; above 12 robots the minimum, median and maximum over the robots."""
    fig, ax = _axes(ax, figsize=(6.5, 3.5))
    near = np.where(np.isfinite(run.nearest), run.nearest, np.nan)
    m = near.shape[1]
    if m > 12:
        with np.errstate(all="ignore"):
            spread = (
                (np.nanmin, f"min over {m} robots"),
                (np.nanmedian, "median"),
                (np.nanmax, f"max over {m} robots"),
            )
            for q, label in spread:
                ax.plot(run.time, q(near, axis=1), label=label)
    else:
        for i, rid in enumerate(run.robot_ids):
            ax.plot(run.time, near[:, i], label=f"MWMR-{rid}")
    r_coll = _setting(run, "dmpc.r_coll", float("nan"))
    if math.isfinite(r_coll):
        ax.axhline(r_coll, color="r", linestyle=":", label="$R_{coll}$")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("distance (m)")
    ax.set_title("distance to the nearest robot")
    if m > 1:
        ax.legend(fontsize=7, ncol=2)
    return fig


def tracking_errors(run: Run, axes: Sequence[Axes] | None = None) -> Figure:
    """Tracking errors ``x − x_d``, ``y − y_d`` (m) and ``θ − θ_d`` (rad, wrapped) of every
    robot over time, on three axes."""
    if axes is None:
        fig = Figure(figsize=(6.5, 6.5))
        axes = fig.subplots(3, 1, sharex=True)
    else:
        fig = axes[0].get_figure()  # type: ignore[assignment]
    error = run.errors
    for c, (ax, name) in enumerate(zip(axes, ("$e_x$ (m)", "$e_y$ (m)", r"$e_\theta$ (rad)"))):
        for i in range(len(run.robot_ids)):
            ax.plot(run.time, error[:, i, c], label=_label(run, i))
        ax.set_ylabel(name)
    axes[-1].set_xlabel("t (s)")
    axes[0].set_title("tracking errors")
    axes[0].legend(fontsize=7, ncol=2)
    return fig  # type: ignore[return-value]


def consensus_error(run: Run, ax: Axes | None = None, *, log: bool = False) -> Figure:
    """The position consensus error (53) over time (``log=True`` for a log scale)."""
    fig, ax = _axes(ax, figsize=(6.5, 3.5))
    values = np.asarray(run.consensus_error)
    ax.plot(run.time, values)
    if log and np.any(values > 0):
        ax.set_yscale("log")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("$e_h$ (m²)")
    ax.set_title("position consensus error (53)")
    return fig


def clearances(run: Run, ax: Axes | None = None) -> Figure:
    """Each robot's clearance to the nearest obstacle surface, with the margin ``R_obs``."""
    fig, ax = _axes(ax, figsize=(6.5, 3.5))
    for i in range(len(run.robot_ids)):
        ax.plot(run.time, run.clearances[:, i], label=_label(run, i))
    r_obs = _setting(run, "dmpc.r_obs", float("nan"))
    if math.isfinite(r_obs) and run.obstacles:
        ax.axhline(r_obs, color="r", linestyle=":", label="$R_{obs}$")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("clearance (m)")
    ax.set_title("clearance to obstacles")
    ax.legend(fontsize=7, ncol=2)
    return fig


def torques(run: Run, axes: Sequence[Axes] | None = None) -> Figure:
    """The applied torques of the four wheels of every robot, one axis per wheel."""
    if axes is None:
        fig = Figure(figsize=(6.5, 7.0))
        axes = fig.subplots(4, 1, sharex=True)
    else:
        fig = axes[0].get_figure()  # type: ignore[assignment]
    t = run.time[:-1]
    for w, ax in enumerate(axes):
        for i in range(len(run.robot_ids)):
            ax.step(t, run.torques[:, i, w], where="post", label=_label(run, i))
        ax.set_ylabel(f"$u_{w + 1}$ (N·m)")
    axes[-1].set_xlabel("t (s)")
    axes[0].set_title("wheel torques")
    axes[0].legend(fontsize=7, ncol=2)
    return fig  # type: ignore[return-value]


def overview(run: Run) -> Figure:
    """Trajectories, tracking errors, distances and consensus error on one figure."""
    fig = Figure(figsize=(14.0, 9.0), layout="constrained")
    grid = fig.add_gridspec(3, 3)
    trajectories(run, fig.add_subplot(grid[:2, :2]))
    tracking_errors(run, [fig.add_subplot(grid[r, 2]) for r in range(3)])
    distances(run, fig.add_subplot(grid[2, 0]))
    consensus_error(run, fig.add_subplot(grid[2, 1]))
    fig.suptitle(f"{run.scenario.name} — {run.controller}, seed {run.seed}")
    return fig
