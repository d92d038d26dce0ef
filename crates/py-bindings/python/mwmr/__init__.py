"""mwmr: distributed MPC with a particle swarm optimizer for mecanum-wheeled robot formations.

The simulation, the controllers, the robot model and the optimizer are Rust; this package
converts Python values and returns NumPy arrays.
"""

from __future__ import annotations

from mwmr._mwmr import (
    ModelError,
    MwmrError,
    PsoError,
    PsoResult,
    pso_minimize,
)

__all__ = [
    "ModelError",
    "MwmrError",
    "PsoError",
    "PsoResult",
    "pso_minimize",
]
