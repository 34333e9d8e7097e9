"""Benchmark: vectorized ``tailkit.dubins.path_lengths`` against OMPL's C++ ``DubinsStateSpace.distance``.

Random pose pairs (seeded) in the 5.18 m x 4.27 m arena, turning radius 0.3 m. OMPL is called once per pair
from Python (that is how a Python planner would use it), so its figure includes the binding overhead.

    python benchmarks/bench_dubins.py [--pairs 1000000] [--ompl-pairs 100000] [--seed 0] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from tailkit.dubins import WORDS, path_lengths
from tailkit.provenance import stamp
from tailkit.storage import write_json

ARENA = (5.18, 4.27)  # m
RADIUS = 0.3  # m


def random_poses(rng: np.random.Generator, n: int) -> np.ndarray:
    """n uniform poses (x, y, theta) in the arena, shape (n, 3); m, m, rad."""
    return np.column_stack(
        [rng.uniform(0.0, ARENA[0], n), rng.uniform(0.0, ARENA[1], n), rng.uniform(-np.pi, np.pi, n)]
    )


def time_tailkit(q0: np.ndarray, q1: np.ndarray, repeat: int) -> tuple[float, np.ndarray, np.ndarray]:
    """Best wall time (s) of ``repeat`` calls of path_lengths, and its lengths and word indices."""
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        lengths, words = path_lengths(q0, q1, RADIUS, return_words=True)
        best = min(best, time.perf_counter() - t0)
    return best, lengths, words


def time_ompl(q0: np.ndarray, q1: np.ndarray) -> tuple[float, np.ndarray] | None:
    """Wall time (s) of OMPL's distance called per pair, and the lengths; None if OMPL is missing."""
    try:
        from ompl import base as ob
    except ImportError:
        return None
    space = ob.DubinsStateSpace(turningRadius=RADIUS)
    s0, s1 = space.allocState(), space.allocState()
    rows0, rows1 = q0.tolist(), q1.tolist()  # plain floats: keep numpy scalar conversion out of the loop
    out = [0.0] * len(rows0)
    distance = space.distance
    t0 = time.perf_counter()
    for i, ((x0, y0, a0), (x1, y1, a1)) in enumerate(zip(rows0, rows1, strict=True)):
        s0.setX(x0)
        s0.setY(y0)
        s0.setYaw(a0)
        s1.setX(x1)
        s1.setY(y1)
        s1.setYaw(a1)
        out[i] = distance(s0, s1)
    elapsed = time.perf_counter() - t0
    return elapsed, np.array(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--pairs", type=int, default=1_000_000, help="pose pairs for tailkit (default 1e6)")
    parser.add_argument("--ompl-pairs", type=int, default=100_000, help="pairs for OMPL (default 1e5)")
    parser.add_argument("--seed", type=int, default=0, help="numpy Generator seed")
    parser.add_argument("--repeat", type=int, default=3, help="tailkit timing repeats (best is reported)")
    parser.add_argument(
        "--json",
        default=str(Path(__file__).resolve().parents[1] / "data" / "bench_dubins.json"),
        help="the JSON record, beside the printout (default %(default)s)",
    )
    args = parser.parse_args(argv)
    if args.pairs < 1 or args.ompl_pairs < 0 or args.repeat < 1:
        parser.error("--pairs and --repeat must be >= 1, --ompl-pairs >= 0")

    rng = np.random.default_rng(args.seed)
    n = max(args.pairs, args.ompl_pairs)
    q0, q1 = random_poses(rng, n), random_poses(rng, n)
    print(f"Dubins lengths, radius {RADIUS} m, arena {ARENA[0]} m x {ARENA[1]} m, seed {args.seed}")

    secs, lengths, words = time_tailkit(q0[: args.pairs], q1[: args.pairs], args.repeat)
    tk_ns = secs / args.pairs * 1e9
    share = np.bincount(words, minlength=len(WORDS)) / args.pairs
    print(
        f"tailkit path_lengths : {args.pairs:>9,d} pairs  {secs:8.3f} s  {tk_ns:9.1f} ns/pair (best of {args.repeat})"
    )
    print("  shortest word share : " + ", ".join(f"{w} {s:.1%}" for w, s in zip(WORDS, share, strict=True)))
    record = {
        "benchmark": "bench_dubins",
        "recorded": stamp(),
        "settings": {k: v for k, v in vars(args).items() if k != "json"},
    }
    record["rows"] = [
        {"what": "tailkit path_lengths", "value": f"{tk_ns:.1f} ns a pair", "note": f"{args.pairs:,d} pairs"}
    ]

    if args.ompl_pairs == 0:
        return _record(args.json, record, 0)
    m = args.ompl_pairs
    result = time_ompl(q0[:m], q1[:m])
    if result is None:
        print("OMPL                 : not installed (pip install ompl); comparison skipped")
        return _record(args.json, record, 0)
    secs_ompl, ref = result
    om_ns = secs_ompl / m * 1e9
    print(f"OMPL distance/pair   : {m:>9,d} pairs  {secs_ompl:8.3f} s  {om_ns:9.1f} ns/pair (Python loop)")
    print(f"speed ratio          : tailkit is {om_ns / tk_ns:.1f}x faster per pair")

    mine = lengths[:m] if m <= args.pairs else path_lengths(q0[:m], q1[:m], RADIUS)
    err = np.abs(mine - ref)
    worst = int(np.argmax(err))
    ok = bool(err[worst] <= 1e-9)
    print(
        f"agreement on OMPL set: max |diff| {err[worst]:.2e} m (pair {worst}), "
        f"{int(np.count_nonzero(err > 1e-9))} pairs above 1e-9 m -> {'OK' if ok else 'MISMATCH'}"
    )
    record["rows"] += [
        {"what": "OMPL distance", "value": f"{om_ns:.1f} ns a pair", "note": f"{m:,d} pairs, a Python loop"},
        {"what": "speed ratio", "value": f"{om_ns / tk_ns:.1f}x", "note": "OMPL's time a pair / tailkit's"},
        {"what": "agreement", "value": f"{err[worst]:.2e} m", "note": "largest length difference"},
    ]
    return _record(args.json, record, 0 if ok else 1)


def _record(path: str, record: dict, code: int) -> int:
    print(f"record written to {write_json(path, record, indent=2)}")
    return code


if __name__ == "__main__":
    raise SystemExit(main())
