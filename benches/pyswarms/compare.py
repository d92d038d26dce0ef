"""Compare mwmr-pso with pyswarms' GlobalBestPSO on the same 28-D problems.

Same functions (sphere, Rosenbrock, Rastrigin, each also shifted), same boxes, 50 particles,
5 and 100 iterations, c1 = c2 = 2, v_max = 0.1 x range, positions clamped to the box
(pyswarms: bh_strategy="nearest"), initial velocities uniform in [-v_max, v_max] on both sides.
pyswarms has a fixed inertia w, so its runs use W (default 0.65, the mean of the paper's
0.9 -> 0.4 schedule); mwmr-pso runs both with the paper's schedule and with the same fixed w.
Evaluations are counted the same way: pyswarms with iters=N evaluates the swarm N times
(checked below by counting calls), and mwmr-pso's `iterations` counts evaluation rounds.

Usage, from the repository root:

    python3 -m venv /tmp/pyswarms-venv
    /tmp/pyswarms-venv/bin/pip install pyswarms numpy
    /tmp/pyswarms-venv/bin/python benches/pyswarms/compare.py [--seeds 20] [--w 0.65] \
        [--r per-particle|per-dimension]

`--r per-dimension` makes mwmr-pso draw r1, r2 afresh for every dimension, as pyswarms does
(like for like); the default, per-particle, is the crate's default ((34) as printed).

The Rust side runs `cargo run --release -p mwmr-pso --example compare_functions` (or pass
`--rust-json FILE` with that command's output). Prints one Markdown table.
"""

from __future__ import annotations

import argparse
import json
import logging
import subprocess
import time
from pathlib import Path

import numpy as np
import pyswarms as ps

D = 28
PARTICLES = 50
ITERATIONS = (5, 100)
REPO = Path(__file__).resolve().parents[2]


def shift(amplitude: float) -> np.ndarray:
    """The shift used by the Rust tests and example: a * sin(1.3 j + 0.7)."""
    return amplitude * np.sin(1.3 * np.arange(D) + 0.7)


def sphere(x: np.ndarray) -> np.ndarray:
    return np.sum(x * x, axis=1)


def rosenbrock(x: np.ndarray) -> np.ndarray:
    a, b = x[:, :-1], x[:, 1:]
    return np.sum(100.0 * (b - a * a) ** 2 + (1.0 - a) ** 2, axis=1)


def rastrigin(x: np.ndarray) -> np.ndarray:
    return np.sum(x * x - 10.0 * np.cos(2.0 * np.pi * x) + 10.0, axis=1)


def shifted(f, s: np.ndarray):
    return lambda x: f(x - s)


PROBLEMS = [
    ("sphere", sphere, 5.12),
    ("sphere_shifted", shifted(sphere, shift(1.5)), 5.12),
    ("rosenbrock", rosenbrock, 2.048),
    ("rosenbrock_shifted", shifted(rosenbrock, shift(0.5)), 2.048),
    ("rastrigin", rastrigin, 5.12),
    ("rastrigin_shifted", shifted(rastrigin, shift(1.5)), 5.12),
]


def run_pyswarms(seeds: int, w: float) -> dict:
    rows = {}
    for name, f, half in PROBLEMS:
        for iters in ITERATIONS:
            vmax = 0.1 * 2.0 * half
            costs, seconds = [], 0.0
            for seed in range(seeds):
                np.random.seed(seed)
                calls = 0

                def counted(x, f=f):
                    nonlocal calls
                    calls += x.shape[0]
                    return f(x)

                opt = ps.single.GlobalBestPSO(
                    n_particles=PARTICLES,
                    dimensions=D,
                    options={"c1": 2.0, "c2": 2.0, "w": w},
                    bounds=(np.full(D, -half), np.full(D, half)),
                    bh_strategy="nearest",
                    velocity_clamp=(-vmax, vmax),
                )
                start = time.perf_counter()
                cost, _ = opt.optimize(counted, iters=iters, verbose=False)
                seconds += time.perf_counter() - start
                assert calls == PARTICLES * iters, (calls, iters)
                costs.append(float(cost))
            rows[(name, iters)] = {
                "mean_best": float(np.mean(costs)),
                "median_best": float(np.median(costs)),
                "ms_per_solve": 1e3 * seconds / seeds,
            }
    return rows


def run_rust(seeds: int, w: float | None, r: str) -> dict:
    cmd = ["cargo", "run", "--quiet", "--release", "-p", "mwmr-pso", "--example",
           "compare_functions", "--", "--seeds", str(seeds), "--r", r]
    if w is not None:
        cmd += ["--w", str(w)]
    out = subprocess.run(cmd, cwd=REPO, check=True, capture_output=True, text=True).stdout
    return {(r["function"], r["iterations"]): r for r in json.loads(out)["rows"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--w", type=float, default=0.65, help="pyswarms' fixed inertia")
    parser.add_argument("--r", choices=["per-particle", "per-dimension"], default="per-particle",
                        help="how mwmr-pso draws r1, r2 (pyswarms: per dimension)")
    parser.add_argument("--rust-json", type=Path, help="output of the Rust example (paper schedule)")
    args = parser.parse_args()
    logging.getLogger("pyswarms").setLevel(logging.WARNING)

    if args.rust_json:
        rust = {(r["function"], r["iterations"]): r for r in json.loads(args.rust_json.read_text())["rows"]}
    else:
        rust = run_rust(args.seeds, None, args.r)
    rust_w = run_rust(args.seeds, args.w, args.r)
    py = run_pyswarms(args.seeds, args.w)

    print(f"28-D, {PARTICLES} particles, {args.seeds} seeds, c1 = c2 = 2, v_max = 0.1 x range; "
          f"mwmr-pso r1, r2 {args.r}; mean (median) best cost; time per solve, serial")
    print()
    print(f"| function | iters | mwmr-pso w 0.9→0.4 | mwmr-pso w {args.w} | pyswarms w {args.w} "
          f"| mwmr-pso ms | pyswarms ms |")
    print("|---|---|---|---|---|---|---|")
    for name, _, _ in PROBLEMS:
        for iters in ITERATIONS:
            r, rw, p = rust[(name, iters)], rust_w[(name, iters)], py[(name, iters)]
            cell = lambda d: f"{d['mean_best']:.3g} ({d['median_best']:.3g})"  # noqa: E731
            print(f"| {name} | {iters} | {cell(r)} | {cell(rw)} | {cell(p)} "
                  f"| {rw['ms_per_solve']:.3f} | {p['ms_per_solve']:.2f} |")


if __name__ == "__main__":
    main()
