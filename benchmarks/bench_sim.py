"""Benchmark: how much faster than real time the physics runs (one core).

Executes each primitive physically (`tailkit.sim.physical_primitives`) with the simulated robot's setup
(`tailkit.sim.robot.simulated_primitive_set`: the paper's masses, frictions and 0.7 m tail, 20 chain links,
dt = 1/120 s with 4 substeps) from the same random starts the calibration uses, and reports simulated
seconds per wall second. Also times the free-body experiment of `tailkit.sim.free_body`. The
simulation's target is at least 20x real time.

    python benchmarks/bench_sim.py [--runs 5]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from tailkit.motion_models import Primitive
from tailkit.provenance import stamp
from tailkit.sim.calibration_runs import CalibrationSetup, one_run
from tailkit.sim.free_body import pulley_experiment
from tailkit.sim.physical_primitives import DriveRules
from tailkit.sim.robot import simulated_primitive_set
from tailkit.sim.scene import SimConfig
from tailkit.storage import write_json
from tailkit.system import TailSystem
from tailkit.world import World


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="runs a primitive (default 5)")
    parser.add_argument(
        "--json",
        default=str(Path(__file__).resolve().parents[1] / "data" / "bench_sim.json"),
        help="the JSON record, beside the printout (default %(default)s)",
    )
    args = parser.parse_args()
    setup = CalibrationSetup(simulated_primitive_set(), World.paper(), SimConfig(), DriveRules())
    print(f"{'primitive':<10}{'runs':>5}{'simulated (s)':>15}{'wall (s)':>10}{'x real time':>13}")
    rows = []
    for p in Primitive:
        sim = wall = 0.0
        for k in range(args.runs):
            t0 = time.perf_counter()
            run = one_run(setup, p, np.random.default_rng(k))
            wall += time.perf_counter() - t0  # includes building the scene
            sim += run.duration
        print(f"{p.name:<10}{args.runs:>5}{sim:>15.2f}{wall:>10.3f}{sim / wall:>13.1f}")
        rows.append(
            {"what": p.name, "value": f"{sim / wall:.1f}x real time", "note": f"{args.runs} runs, {wall:.2f} s"}
        )
    t0 = time.perf_counter()
    run = pulley_experiment(TailSystem.paper())
    wall = time.perf_counter() - t0
    sim = run.robot_travel[-1] / 0.4
    print(f"{'free body':<10}{1:>5}{sim:>15.2f}{wall:>10.3f}{sim / wall:>13.1f}")
    rows.append({"what": "free body", "value": f"{sim / wall:.1f}x real time", "note": f"1 run, {wall:.2f} s"})
    record = {
        "benchmark": "bench_sim",
        "recorded": stamp(),
        "settings": {k: v for k, v in vars(args).items() if k != "json"},
        "rows": rows,
    }
    print(f"record written to {write_json(args.json, record, indent=2)}")


if __name__ == "__main__":
    main()
