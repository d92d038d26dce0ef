"""mwmr: distributed MPC with a particle swarm optimizer for mecanum-wheeled robot formations.

The simulation, the controllers, the robot model and the optimizer are Rust; this package
converts Python values and returns NumPy arrays. Plots live in :mod:`mwmr.plot` (needs
matplotlib: ``pip install mwmr[plot]``), imported only when used.

>>> import mwmr
>>> s = mwmr.Scenario.load("scenarios/example1.toml")   # doctest: +SKIP
>>> s.duration = 2.0                                     # doctest: +SKIP
>>> r = mwmr.run(s, seed=1)                              # doctest: +SKIP
>>> r.poses.shape, r.summary["rms"]                      # doctest: +SKIP
>>> r.to_html("run.html")                                # doctest: +SKIP
>>> mwmr.sweep(s, seeds=range(4), grid={"pso.particles": [50, 100]})  # doctest: +SKIP
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from mwmr._mwmr import (
    ModelError,
    MwmrError,
    PsoError,
    PsoResult,
    RobotModel,
    Run,
    Scenario,
    ScenarioError,
    Section,
    compare,
    pso_minimize,
    run,
)
from mwmr.sweep import SweepResult, sweep

if TYPE_CHECKING:  # at runtime `plot` is imported on first use (see __getattr__ below)
    from mwmr import plot as plot

__all__ = [
    "ModelError",
    "MwmrError",
    "PsoError",
    "PsoResult",
    "RobotModel",
    "Run",
    "Scenario",
    "ScenarioError",
    "Section",
    "SweepResult",
    "compare",
    "plot",
    "pso_minimize",
    "run",
    "sweep",
]


def __getattr__(name: str) -> object:
    # `mwmr.plot` needs matplotlib: import it on first use, so NumPy-only installs work.
    if name == "plot":
        import importlib

        return importlib.import_module("mwmr.plot")
    raise AttributeError(f"module 'mwmr' has no attribute {name!r}")
