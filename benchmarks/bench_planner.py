"""Benchmark: tailkit's particle RRT (growth and search) against OMPL's C++ geometric RRT, in one run.

What is measured (wall times with ``time.perf_counter``; the machine may be shared):

0. Warm-up, untimed in the comparison: a ``--warmup-nodes`` growth and its `Search`, so that numba has
   compiled (or loaded from its cache) every kernel of growth and search before anything is timed. Its wall
   time is printed as the first-call time: compile time with an empty numba cache, cache loading otherwise.
1. tailkit growth (``PlannerConfig.chunks`` = 2 worker threads; OMPL's RRT is single-threaded): ``grow_tree``
   from (-1, 1, 0) in ``World.paper()`` with ``PrimitiveSet.paper()``, clockwise rotations only, ``--nodes``
   vertices of ``--particles`` particles each. Reported: wall time, vertices/s, the tree's arrays
   (``Tree.nbytes()``) and the process's peak RSS (``ru_maxrss``) right after growth, next to the RSS before
   it (imports, world, primitives and the warm-up). Also its CPU time (all threads, ``time.process_time``),
   against OMPL's, as a second ratio that other processes on a shared machine disturb less.
   Peak Python/numpy allocations (``tracemalloc``) are taken in a separate, untimed second pass of
   ``--trace-nodes`` vertices (tracing slows growth by roughly 70%, so it never touches the timed pass).
   Its default, 70,000, is past the 65,536 vertices from which batches have their largest size
   (``max_batch`` / ``batch_fraction``), so the batch temporaries reach their full size; beyond the tree's
   arrays they stay about the same for larger trees. tracemalloc sees numpy arrays and Python objects (numba
   kernels allocate their outputs as numpy arrays).
2. Search: construction of ``Search(tree, goal=(1, -1, pi))`` (the alpha-independent sums, once), then
   ``plan([a1, 1 - a1, 0])`` for the paper's a1 values, ``--repeat`` times each; the median and best
   milliseconds per re-search, and each plan's primitive counts and predicted execution time.
3. OMPL: ``geometric.RRT`` with its defaults (range from the space's extent, default nearest-neighbour
   structure) in SE2 over the same arena, with ``AllValidStateValidityChecker`` and goal bias 0, so every
   iteration adds exactly one vertex and no sample is ever drawn at the goal (the goal is a single state with
   threshold 1e-12, never hit). It stops at ``--ompl-nodes`` vertices by a ``PlannerTerminationCondition``
   built from a Python callable: RRT evaluates it once per iteration, so the callable just counts its calls
   (no call back into OMPL). The count is checked afterwards against ``getPlannerData().numVertices()``.
   A C++-to-Python call per iteration is not free: its cost is bounded by timing ``ptc.eval()`` from Python
   (a round trip, so an upper bound: about 0.1 us, against OMPL's ~20 us mean iteration to 250,000 vertices).
   As a cross-check a second, fresh RRT then runs for the same wall time under a pure C++
   ``timedPlannerTerminationCondition``; its rate is printed too (its tree ends a little larger, and on a
   shared machine run-to-run noise is often larger than the callback's cost).
   The C heap in use (glibc ``mallinfo2``) grows over the counted run by the memory of OMPL's tree.

tailkit carries P weighted particle poses and the edge costs a vertex, and checks the object's and the robot's
clearance from the walls (and obstacles, if any); OMPL carries one SE2 state and checks nothing, so the ratio
compares very different work per vertex.

    python benchmarks/bench_planner.py [--nodes 250000] [--particles 64] [--seed 0] [--repeat 20]
                                       [--trace-nodes 70000] [--ompl-nodes 250000] [--warmup-nodes 2000]
"""

from __future__ import annotations

import argparse
import ctypes
import gc
import resource
import statistics
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

from tailkit.planning.rrt import PlannerConfig, grow_tree
from tailkit.planning.search import PlanningError, Search
from tailkit.planning.tree import Tree
from tailkit.primitives import PrimitiveSet
from tailkit.provenance import stamp
from tailkit.storage import write_json
from tailkit.world import World

START = (-1.0, 1.0, 0.0)  # object start pose (m, m, rad)
GOAL = (1.0, -1.0, np.pi)  # goal pose of the search
ALPHA1 = (1e-5, 1e-4, 2e-4, 3e-4)  # the paper's alpha1 values (alpha2 = 1 - alpha1, alpha3 = 0)
MB = 1e6


def peak_rss_mb() -> float:
    """Peak resident set size of this process so far (MB); ru_maxrss is KiB on Linux, bytes on macOS."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / MB if sys.platform == "darwin" else peak * 1024 / MB


def rss_mb() -> float | None:
    """Current resident set size (MB) from /proc (Linux); None elsewhere."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) * 1024 / MB
    except OSError:
        pass
    return None


class _MallInfo2(ctypes.Structure):
    _fields_ = [
        (name, ctypes.c_size_t)
        for name in ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks", "fordblks")
    ] + [("keepcost", ctypes.c_size_t)]


def heap_in_use_mb() -> float | None:
    """Bytes the C heap (glibc malloc, so also C++ new) has handed out and not freed (MB); None without glibc.

    Unlike RSS, this is not hidden by memory freed earlier and reused; Python's own small objects live in
    pymalloc arenas mapped outside malloc and are not counted.
    """
    try:
        libc = ctypes.CDLL(None)
        fn = libc.mallinfo2
    except (OSError, AttributeError):
        return None
    fn.restype = _MallInfo2
    info = fn()
    return (info.uordblks + info.hblkhd) / MB


def _counter(limit: int):
    """A condition for OMPL: true from its ``limit``-th call on; and a getter of the calls so far."""
    calls = 0

    def done() -> bool:
        nonlocal calls
        calls += 1
        return calls >= limit

    return done, lambda: calls


def config(nodes: int, particles: int) -> PlannerConfig:
    return PlannerConfig(n_nodes=nodes, n_particles=particles, directions=(-1,))


def grow(world: World, primitives: PrimitiveSet, nodes: int, particles: int, seed: int) -> Tree:
    return grow_tree(
        start=START,
        world=world,
        primitive_set=primitives,
        config=config(nodes, particles),
        rng=np.random.default_rng(seed),
        progress=False,
    )


def bench_growth(world: World, primitives: PrimitiveSet, nodes: int, particles: int, seed: int) -> tuple[Tree, dict]:
    """Timed growth; its wall time, rate, array bytes and RSS figures."""
    gc.collect()
    rss_before = rss_mb()
    c0, t0 = time.process_time(), time.perf_counter()
    tree = grow(world, primitives, nodes, particles, seed)
    secs, cpu = time.perf_counter() - t0, time.process_time() - c0
    return tree, {
        "secs": secs,
        "cpu": cpu,
        "vertices": len(tree),
        "rate": len(tree) / secs,
        "tree_mb": tree.nbytes() / MB,
        "rss_before_mb": rss_before,
        "peak_rss_mb": peak_rss_mb(),
    }


def bench_warmup(world: World, primitives: PrimitiveSet, nodes: int, particles: int, seed: int) -> float:
    """Wall time (s) of a first small growth and search: numba compiles (or loads) its kernels here."""
    t0 = time.perf_counter()
    Search(grow(world, primitives, nodes, particles, seed), goal=GOAL)
    return time.perf_counter() - t0


def bench_trace(world: World, primitives: PrimitiveSet, nodes: int, particles: int, seed: int) -> dict:
    """Untimed growth under tracemalloc: peak traced allocations against the tree's own arrays."""
    gc.collect()
    tracemalloc.start()
    t0 = time.perf_counter()
    tree = grow(world, primitives, nodes, particles, seed)
    secs = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return {"vertices": len(tree), "secs": secs, "peak_mb": peak / MB, "tree_mb": tree.nbytes() / MB}


def bench_search(tree: Tree, repeat: int) -> dict:
    """Search construction time, then median/best ms of plan() for every alpha1, and the plans."""
    t0 = time.perf_counter()
    search = Search(tree, goal=GOAL)
    ctor = time.perf_counter() - t0
    rows = []
    for a1 in ALPHA1:
        alpha = [a1, 1.0 - a1, 0.0]
        times, plan, error = [], None, None
        for _ in range(repeat):
            t0 = time.perf_counter()
            try:
                plan = search.plan(alpha)
            except PlanningError as e:
                error = str(e)
                break
            times.append(time.perf_counter() - t0)
        rows.append(
            {
                "alpha1": a1,
                "median_ms": statistics.median(times) * 1e3 if times else None,
                "best_ms": min(times) * 1e3 if times else None,
                "plan": plan,
                "error": error,
            }
        )
    return {"ctor_secs": ctor, "candidates": int(search.candidates.size), "rows": rows}


def _ompl_rrt(ob, og, bounds: tuple[float, float, float, float], range_: float):
    """A set-up RRT in SE2 over ``bounds`` (xmin, ymin, xmax, ymax), every state valid, goal never hit."""
    space = ob.SE2StateSpace()
    b = ob.RealVectorBounds(2)
    xmin, ymin, xmax, ymax = bounds
    b.setLow(0, xmin)
    b.setHigh(0, xmax)
    b.setLow(1, ymin)
    b.setHigh(1, ymax)
    space.setBounds(b)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(ob.AllValidStateValidityChecker(si))
    si.setup()
    start, goal = space.allocState(), space.allocState()
    start.setX(START[0])
    start.setY(START[1])
    start.setYaw(START[2])
    goal.setX(GOAL[0])
    goal.setY(GOAL[1])
    goal.setYaw(GOAL[2])
    pdef = ob.ProblemDefinition(si)
    pdef.setStartAndGoalStates(start, goal, 1e-12)  # copies the states
    rrt = og.RRT(si)
    rrt.setGoalBias(0.0)  # never sample the goal: it is never reached, the tree only grows
    if range_ > 0:
        rrt.setRange(range_)
    rrt.setProblemDefinition(pdef)
    rrt.setup()
    return space, si, pdef, rrt


def _num_vertices(ob, si, rrt) -> int:
    data = ob.PlannerData(si)
    rrt.getPlannerData(data)
    return data.numVertices()


def bench_ompl(bounds: tuple[float, float, float, float], nodes: int, seed: int, range_: float, check: bool):
    """OMPL's RRT grown to ``nodes`` vertices (and a C++-only timed reference run); {"missing": why} without OMPL."""
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError as e:
        return {"missing": f"{type(e).__name__}: {e}"}
    ou.setLogLevel(ou.LOG_WARN)
    ou.RNG.setSeed(seed + 1)  # OMPL seeds must be > 0
    space, si, pdef, rrt = _ompl_rrt(ob, og, bounds, range_)
    # RRT::solve evaluates the condition once per iteration and, with every motion valid, adds one vertex
    # per iteration: the start plus nodes - 1 iterations make nodes vertices.
    done, calls = _counter(nodes)
    ptc = ob.PlannerTerminationCondition(done)
    gc.collect()
    heap0 = heap_in_use_mb()
    c0, t0 = time.process_time(), time.perf_counter()
    status = rrt.solve(ptc)
    secs, cpu = time.perf_counter() - t0, time.process_time() - c0
    heap1 = heap_in_use_mb()
    vertices = _num_vertices(ob, si, rrt)
    out = {
        "secs": secs,
        "cpu": cpu,
        "vertices": vertices,
        "rate": vertices / secs,
        "status": status.asString(),
        "range": rrt.getRange(),
        "evaluations": calls(),
        "heap_mb": None if heap0 is None or heap1 is None else heap1 - heap0,
    }
    del ptc, rrt, pdef, si, space
    # Cost of one evaluation of a Python-callable condition, timed from Python through ptc.eval(): it also
    # pays a Python-to-C++ call, so it bounds from above what RRT pays an iteration for the callback.
    probe = ob.PlannerTerminationCondition(_counter(2**62)[0])  # the same callable, never true
    k = 200_000
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(k):
            probe.eval()
        best = min(best, (time.perf_counter() - t0) / k)
    del probe
    out["callback_ns"] = best * 1e9
    out["callback_share"] = best * (vertices - 1) / secs
    gc.collect()
    if check:
        space, si, pdef, rrt = _ompl_rrt(ob, og, bounds, range_)
        t0 = time.perf_counter()
        rrt.solve(ob.timedPlannerTerminationCondition(secs))
        ref_secs = time.perf_counter() - t0
        ref_vertices = _num_vertices(ob, si, rrt)
        out |= {"ref_secs": ref_secs, "ref_vertices": ref_vertices, "ref_rate": ref_vertices / ref_secs}
        del rrt, pdef, si, space
        gc.collect()
    return out


def _fmt(v: float | None, spec: str, none: str = "n/a") -> str:
    return none if v is None else format(v, spec)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--nodes", type=int, default=250_000, help="tailkit tree vertices (default 250,000)")
    parser.add_argument("--particles", type=int, default=64, help="particles a vertex (default 64)")
    parser.add_argument("--seed", type=int, default=0, help="numpy Generator seed (OMPL gets seed + 1)")
    parser.add_argument("--repeat", type=int, default=20, help="re-searches timed per alpha (default 20)")
    parser.add_argument(
        "--trace-nodes", type=int, default=70_000, help="vertices of the untimed tracemalloc pass (0: skip)"
    )
    parser.add_argument("--ompl-nodes", type=int, default=250_000, help="OMPL RRT vertices (0: skip OMPL)")
    parser.add_argument(
        "--warmup-nodes", type=int, default=2000, help="vertices of the untimed first growth (JIT warm-up)"
    )
    parser.add_argument("--ompl-range", type=float, default=0.0, help="OMPL RRT range (0: OMPL's default)")
    parser.add_argument(
        "--no-ompl-check", action="store_true", help="skip OMPL's C++-only timed reference run (callback cost)"
    )
    parser.add_argument(
        "--json",
        default=str(Path(__file__).resolve().parents[1] / "data" / "bench_planner.json"),
        help="the JSON record, beside the printout (default %(default)s)",
    )
    args = parser.parse_args(argv)
    if args.nodes < 2 or args.particles < 1 or args.repeat < 1 or args.warmup_nodes < 2:
        parser.error("--nodes and --warmup-nodes must be >= 2, --particles and --repeat >= 1")
    if args.trace_nodes < 0 or args.ompl_nodes < 0 or args.ompl_range < 0:
        parser.error("--trace-nodes, --ompl-nodes and --ompl-range must be >= 0")
    if 0 < args.trace_nodes < 2 or 0 < args.ompl_nodes < 2:
        parser.error("--trace-nodes and --ompl-nodes must be 0 (skip) or >= 2")

    world, primitives = World.paper(), PrimitiveSet.paper()
    P = args.particles
    print(
        f"Particle RRT benchmark: start {START}, clockwise only, P = {P}, seed {args.seed}, "
        f"arena {world.bounds} m, {len(world.obstacles)} obstacles"
    )

    # 0. Warm-up: numba compiles or loads every kernel.
    jit = bench_warmup(world, primitives, args.warmup_nodes, P, args.seed)
    print(f"\n[warm-up] {args.warmup_nodes:,}-vertex growth and its Search, first calls: {jit:.2f} s")

    # 1. Timed growth.
    tree, g = bench_growth(world, primitives, args.nodes, P, args.seed)
    print(
        f"\n[tailkit growth] {g['vertices']:,} vertices in {g['secs']:.2f} s = {g['rate']:,.0f} vertices/s; "
        f"tree arrays {g['tree_mb']:.1f} MB ({g['tree_mb'] * MB / g['vertices']:,.0f} B/vertex); "
        f"RSS before {_fmt(g['rss_before_mb'], '.1f')} MB, peak RSS after growth {g['peak_rss_mb']:.1f} MB"
    )

    # 2. Search.
    s = bench_search(tree, args.repeat)
    print(
        f"\n[tailkit search] Search(tree, goal={tuple(round(v, 4) for v in GOAL)}) built in "
        f"{s['ctor_secs'] * 1e3:.1f} ms; {s['candidates']} vertices in the goal region"
    )
    search_rows = []
    for r in s["rows"]:
        name = f"re-search alpha1 = {r['alpha1']:g}"
        if r["error"]:
            print(f"  alpha1 = {r['alpha1']:g}: no plan ({r['error']})")
            search_rows.append((name, "no plan", "no vertex in the goal region"))
            continue
        plan = r["plan"]
        counts = ", ".join(f"{k} {v}" for k, v in plan.counts.items())
        print(
            f"  alpha1 = {r['alpha1']:g}: median {r['median_ms']:.3f} ms, best {r['best_ms']:.3f} ms "
            f"over {args.repeat}; {len(plan)} steps, counts {plan.counts}, time {plan.time:.1f} s"
        )
        search_rows.append((name, f"{r['median_ms']:.3f} ms", f"median of {args.repeat}; {counts}; {plan.time:.1f} s"))
    del tree, s["rows"]  # free the tree (plans hold copies) before the other passes

    # 3. OMPL.
    o = None
    if args.ompl_nodes:
        o = bench_ompl(world.bounds, args.ompl_nodes, args.seed, args.ompl_range, not args.no_ompl_check)
        if "missing" in o:
            print(f"\n[OMPL] skipped: OMPL is not importable ({o['missing']}); pip install 'tailkit[bench]'")
            o = None
        else:
            print(
                f"\n[OMPL RRT] {o['vertices']:,} vertices in {o['secs']:.2f} s = {o['rate']:,.0f} vertices/s "
                f"(Python callable counting iterations as the termination condition; status {o['status']}; "
                f"range {o['range']:.3f}); C heap growth {_fmt(o['heap_mb'], '.1f')} MB"
            )
            if o["vertices"] != args.ompl_nodes or o["evaluations"] != args.ompl_nodes:
                print(
                    f"  note: asked for {args.ompl_nodes:,} vertices; the condition was evaluated "
                    f"{o['evaluations']:,} times and the planner holds {o['vertices']:,}"
                )
            print(
                f"  termination callback: <= {o['callback_ns']:.0f} ns an evaluation (ptc.eval() from Python), "
                f"i.e. <= {o['callback_share'] * 100:.1f}% of OMPL's wall time"
            )
            if "ref_vertices" in o:
                print(
                    f"  C++-only reference (fresh RRT, timedPlannerTerminationCondition {o['ref_secs']:.2f} s): "
                    f"{o['ref_vertices']:,} vertices = {o['ref_rate']:,.0f} vertices/s "
                    f"({(o['ref_rate'] / o['rate'] - 1) * 100:+.1f}% vs the counted run; run-to-run noise included)"
                )
    else:
        print("\n[OMPL] skipped (--ompl-nodes 0)")

    # 1b. Untimed tracemalloc pass.
    t = None
    if args.trace_nodes:
        t = bench_trace(world, primitives, args.trace_nodes, P, args.seed)
        print(
            f"\n[tailkit tracemalloc pass, untimed] {t['vertices']:,} vertices: peak traced {t['peak_mb']:.1f} MB, "
            f"tree arrays {t['tree_mb']:.1f} MB, transient {t['peak_mb'] - t['tree_mb']:.1f} MB "
            f"({t['secs']:.1f} s under tracing)"
        )

    # Summary.
    rows = [
        ("first calls (JIT or cache load)", f"{jit:.2f} s", f"{args.warmup_nodes:,}-vertex growth + Search, untimed"),
        ("tailkit growth wall time", f"{g['secs']:.2f} s", f"{g['vertices']:,} vertices, P = {P}"),
        ("tailkit growth CPU time", f"{g['cpu']:.2f} s", "all threads"),
        ("tailkit growth rate", f"{g['rate']:,.0f} vertices/s", f"{g['rate'] * P:,.0f} particles/s"),
        ("tailkit tree arrays", f"{g['tree_mb']:.1f} MB", "Tree.nbytes()"),
        (
            "process peak RSS after growth",
            f"{g['peak_rss_mb']:.1f} MB",
            f"before: {_fmt(g['rss_before_mb'], '.1f')} MB",
        ),
    ]
    if t is not None:
        rows.append(
            (
                "tracemalloc peak (untimed pass)",
                f"{t['peak_mb']:.1f} MB",
                f"{t['vertices']:,} vertices; arrays {t['tree_mb']:.1f} MB"
                f" + transient {t['peak_mb'] - t['tree_mb']:.1f} MB",
            )
        )
    rows.append(("Search construction", f"{s['ctor_secs'] * 1e3:.1f} ms", f"{s['candidates']} goal candidates"))
    rows += search_rows
    if o is not None:
        rows += [
            ("OMPL RRT wall time", f"{o['secs']:.2f} s", f"{o['vertices']:,} vertices, SE2, all valid"),
            ("OMPL RRT CPU time", f"{o['cpu']:.2f} s", "one thread"),
            ("OMPL RRT rate", f"{o['rate']:,.0f} vertices/s", "incl. Python termination callback"),
            (
                "OMPL termination callback",
                f"<= {o['callback_ns']:.0f} ns/iter",
                f"<= {o['callback_share'] * 100:.1f}% of OMPL's wall time",
            ),
        ]
        if "ref_rate" in o:
            rows.append(("OMPL RRT rate, C++-only stop", f"{o['ref_rate']:,.0f} vertices/s", "timed, same duration"))
        if o["heap_mb"] is not None:
            mb = o["heap_mb"]
            per = f"{mb * MB / o['vertices']:,.0f} B/vertex"
            rows.append(("OMPL tree memory (C heap)", f"{mb:.1f} MB", f"{per}; malloc in use over the solve"))
        rows.append(
            ("rate ratio tailkit / OMPL", f"{g['rate'] / o['rate']:.3f}", f"OMPL {o['rate'] / g['rate']:.1f}x faster")
        )
        # Time to the same number of vertices (the planner's speed target: at most 0.5).
        t_ratio = (g["secs"] / g["vertices"]) / (o["secs"] / o["vertices"])
        rows.append(("time ratio tailkit / OMPL", f"{t_ratio:.3f}", "per vertex; target <= 0.5"))
        # CPU seconds (all threads) per vertex: tailkit's two threads against OMPL's one; less sensitive than
        # wall time to other processes on a shared machine.
        c_ratio = (g["cpu"] / g["vertices"]) / (o["cpu"] / o["vertices"])
        rows.append(("CPU-time ratio tailkit / OMPL", f"{c_ratio:.3f}", "per vertex, all threads"))
        if "ref_rate" in o:
            rows.append(
                ("ratio vs C++-only OMPL", f"{g['rate'] / o['ref_rate']:.3f}", "tailkit / OMPL with the timed stop")
            )
    w0, w1 = max(len(r[0]) for r in rows), max(len(r[1]) for r in rows)
    print("\nSummary")
    print("-" * (w0 + w1 + 40))
    for name, value, note in rows:
        print(f"{name:<{w0}}  {value:>{w1}}  {note}")
    print("-" * (w0 + w1 + 40))
    record = {
        "benchmark": "bench_planner",
        "recorded": stamp(),
        "settings": {k: v for k, v in vars(args).items() if k != "json"},
    }
    record["rows"] = [{"what": name, "value": value, "note": note} for name, value, note in rows]
    print(f"record written to {write_json(args.json, record, indent=2)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
