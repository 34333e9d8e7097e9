"""Benchmark: how much faster than real time the pymunk scene runs (one core).

Drives the robot through the robot motions <u-, u, u+> of each primitive (tailkit.primitives) for the
paper's setup, 20 chain links, dt = 1/120 s with 4 substeps, and reports simulated seconds per wall
second. The issue's target is at least 20x real time.

    python benchmarks/bench_sim.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from tailkit.primitives import Primitive, Primitives
from tailkit.sim.scene import Scene
from tailkit.world import World


def run(primitive: Primitive, primitives: Primitives) -> tuple[float, float]:
    """Simulated and wall seconds of one primitive's motions from a fixed start."""
    obj, robot = np.array([0.0, 0.0, 0.0]), np.array([-0.9, -0.2, 0.0])
    motions = primitives.motions(primitive, obj, robot, 0.0, 1)
    scene = Scene(primitives.system, World.paper(), obj, robot)
    t0 = time.perf_counter()
    for part in motions.parts:
        scene.drive(part, motions.speed)
    scene.settle(1.0)
    return scene.time, time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs a primitive (best is reported)")
    args = parser.parse_args()
    primitives = Primitives.paper()
    print(f"{'primitive':<10}{'simulated (s)':>15}{'wall (s)':>10}{'x real time':>13}")
    for p in Primitive:
        sim, wall = min((run(p, primitives) for _ in range(args.repeat)), key=lambda r: r[1])
        print(f"{p.name:<10}{sim:>15.2f}{wall:>10.3f}{sim / wall:>13.1f}")


if __name__ == "__main__":
    main()
