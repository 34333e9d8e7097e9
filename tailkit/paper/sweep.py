"""Seed sweeps of the planning figures (Fig. 8, Fig. 12) on any ``concurrent.futures`` executor, Dask by default.

A sweep is a list of `SweepTask` (one tree: a figure, a seed, a size and the planner's options). `run_sweep`
submits the tasks whose key is not yet in the JSON-lines results file, appends one line per task as it
finishes (flushed, so an interrupted sweep loses at most the tasks that were running) and so resumes
without redoing finished work. `dask_executor` gives a ``distributed`` client's executor on a
``LocalCluster`` (default) or on the scheduler at an address. `fig8_frequencies` and `fig12_frequencies`
count, over the seeds, how often each preference gives the paper's kind of plan.

`run_sweep` holds a lock on its results file (`results_lock`): a second sweep on the same file is refused
at once instead of duplicating every record. Every line it writes is strict JSON (a record holding NaN or
infinity is recorded as an error), and `read_results` refuses a middle line that is not a record.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections import Counter
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures import Executor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from tailkit.errors import TailkitError
from tailkit.paper import DIRECTIONS, FIG8_ALPHA1, FIG12_PREFERENCES, GOAL, ROBOT_START, START
from tailkit.paper.regimes import (
    PAPER_KINDS,
    SAFER_BY,
    SAFETY_FROM,
    best_by_label,
    composition,
    goal_plan_census,
    in_paper_order,
    lower_hull,
    paper_kind,
    regime_map,
    safety_trade,
    time_allowance,
)
from tailkit.planning.rrt import NEAREST_RULES, PlannerConfig, grow_tree
from tailkit.planning.search import GOAL_TERMS, J1_READINGS, J2_READINGS, Search
from tailkit.primitives import PrimitiveSet
from tailkit.provenance import stamp
from tailkit.storage import FolderLock, cut_torn_line, parse_json
from tailkit.validation import integer_at_least
from tailkit.world import World

FIGURES = ("fig8", "fig12")
#: The alpha1 values at which a Fig. 12 record measures what raising alpha3 does (`safety_trade`).
TRADE_ALPHA1 = tuple(float(a) for a in np.logspace(-6, -2.5, 15))
#: The paper's kind of plan for each Fig. 8 preference (`tailkit.paper.regimes.PAPER_KINDS`).
FIG8_KINDS = dict(zip(FIG8_ALPHA1, PAPER_KINDS, strict=True))
#: The seed sets the frequency table reports apart: the readings were chosen on the first, the second is held out.
SEED_SETS = ((0, 10), (10, 20))


@dataclass(frozen=True)
class SweepTask:
    """One tree of a sweep and the plans searched in it.

    Attributes:
        figure: "fig8" (open arena, the four alpha1 values) or "fig12" (obstacle, the three paths).
        seed: the tree's seed.
        n_nodes, n_particles: tree size.
        nearest: NEAREST rule (`tailkit.planning.rrt.NEAREST_RULES`; default `PlannerConfig`'s).
        goal_term, j1, j2: the search's readings (`tailkit.planning.search.Search`; default its own).
    """

    figure: str
    seed: int
    n_nodes: int = 250_000
    n_particles: int = 64
    nearest: str = PlannerConfig.nearest
    goal_term: str = GOAL_TERMS[0]
    j1: str = J1_READINGS[0]
    j2: str = J2_READINGS[0]

    def __post_init__(self) -> None:
        if self.figure not in FIGURES:
            raise TailkitError(f"figure must be one of {FIGURES}, got {self.figure!r}")
        integer_at_least(self.seed, "seed", 0)
        PlannerConfig(n_nodes=self.n_nodes, n_particles=self.n_particles, nearest=self.nearest)  # validates
        for name, allowed in (("goal_term", GOAL_TERMS), ("j1", J1_READINGS), ("j2", J2_READINGS)):
            if getattr(self, name) not in allowed:
                raise TailkitError(f"{name} must be one of {allowed}, got {getattr(self, name)!r}")

    @property
    def key(self) -> str:
        """Identifies the task in a results file."""
        readings = f"{self.nearest}/{self.goal_term}/{self.j1}/{self.j2}"
        return f"{self.figure}/{readings}/{self.n_nodes}x{self.n_particles}/seed{self.seed}"


def sweep_tasks(figures: Iterable[str], seeds: Iterable[int], **options: object) -> list[SweepTask]:
    """Every figure x seed as a task; ``options`` are `SweepTask`'s other fields."""
    return [SweepTask(f, int(s), **options) for f in figures for s in seeds]  # type: ignore[arg-type]


def _preferences(figure: str) -> dict[str, tuple[float, float, float]]:
    if figure == "fig8":
        return {f"{a1:g}": (a1, 1.0 - a1, 0.0) for a1 in FIG8_ALPHA1}
    return dict(FIG12_PREFERENCES)


def run_task(task: SweepTask) -> dict:
    """Grow the task's tree and search its plans; a JSON-ready record (SI units, J1 in ms)."""
    world = World.paper() if task.figure == "fig8" else World.fig12()
    config = PlannerConfig(
        n_nodes=task.n_nodes, n_particles=task.n_particles, directions=DIRECTIONS, nearest=task.nearest, chunks=2
    )
    tree = grow_tree(
        START, world, PrimitiveSet.paper(), config, np.random.default_rng(task.seed), ROBOT_START, progress=False
    )
    search = Search(tree, GOAL, goal_term=task.goal_term, j1=task.j1, j2=task.j2)
    plans = {}
    for label, alpha in _preferences(task.figure).items():
        plan = search.plan(alpha)
        plans[label] = {
            "primitives": [p.name for p in plan.kinds],
            "counts": plan.counts,
            "kind": paper_kind(plan.kinds),
            "nodes": plan.nodes.tolist(),
            "time_s": plan.time,
            "collision_likelihood": plan.collision_likelihood,
            "costs": plan.costs,
        }
    record: dict = {"key": task.key, "task": asdict(task), "plans": plans, "recorded": stamp()}
    record["goal_plans"] = goal_plan_census(search)
    if task.figure == "fig8":
        # Why a regime is missing: where each composition wins, each composition's best plan, and the plans
        # on the lower convex hull of (J1, J2), the only ones any alpha picks.
        regimes = regime_map(search)
        record["regimes"] = [[r.low, r.high, r.label] for r in regimes]
        record["paper_order"] = in_paper_order(regimes)
        record["best"] = {label: best_by_label(search, alpha) for label, alpha in _preferences("fig8").items()}
        J = search.objectives()
        record["hull"] = [
            [float(J[i, 0]), float(J[i, 1]), composition(tree.kinds[tree.path_to(int(search.candidates[i]))[1:]])]
            for i in lower_hull(J[:, :2])
        ]
    else:
        record["safety_trade"] = {
            take: {f"{a1:.3g}": safety_trade(search, a1, take) for a1 in TRADE_ALPHA1} for take in SAFETY_FROM
        }
    return record


def read_results(path: str | os.PathLike) -> list[dict]:
    """The records of a JSON-lines results file (a torn last line, from an interruption, is skipped).

    Every other line must be a JSON object with a string ``key`` (parsed with `tailkit.storage.parse_json`'s
    limits); TailkitError naming the line if not.
    """
    p = Path(path)
    if not p.exists():
        return []
    out = []
    with open(p, "rb") as fh:
        for number, line in enumerate(fh, 1):
            if not line.strip():
                continue
            try:
                record = parse_json(line, f"{p} line {number}")
            except TailkitError:
                if fh.read().strip():  # only the last line may be torn
                    raise
                break
            if not isinstance(record, dict) or not isinstance(record.get("key"), str):
                raise TailkitError(f"{p} line {number} is not a sweep record (a JSON object with a 'key' string)")
            out.append(record)
    return out


def results_lock(out: str | os.PathLike) -> FolderLock:
    """The exclusive lock of a results file (``.<name>.lock`` beside it, see `tailkit.storage.FolderLock`)."""
    out = Path(out)
    return FolderLock(out.parent, f".{out.name}.lock", f"another sweep writing {out.name}")


def check_scheduler_address(address: str) -> str:
    """``address`` if it names a Dask scheduler's host and port (``tcp://host:8786``); TailkitError if not."""
    from distributed.comm.addressing import get_address_host_port

    try:
        _, port = get_address_host_port(address)
    except ValueError as exc:
        raise TailkitError(
            f"--scheduler {address!r} is not a scheduler address such as tcp://host:8786 ({exc})"
        ) from None
    if not 0 < port < 65536:
        raise TailkitError(f"--scheduler {address!r}: port {port} is not in 1-65535")
    return address


def run_sweep(
    tasks: Sequence[SweepTask], out: str | os.PathLike, executor: Executor, progress: bool = True, lock: bool = True
) -> list[dict]:
    """Run the tasks not yet finished in ``out`` on ``executor``, appending each record as it finishes.

    Args:
        tasks: the sweep.
        out: JSON-lines file; finished tasks (records without "error") are not run again.
        executor: any ``concurrent.futures.Executor`` (a Dask client's ``get_executor()``, a process pool).
        progress: show a progress bar.
        lock: hold `results_lock` while running (False when the caller holds it already).
    Returns:
        The successful records of every task, in task order (failed tasks are recorded with their error and
        run again on the next call).
    """
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with results_lock(out) if lock else contextlib.nullcontext():
        return _run_sweep(tasks, out, executor, progress)


def _run_sweep(tasks: Sequence[SweepTask], out: Path, executor: Executor, progress: bool) -> list[dict]:
    """`run_sweep`'s work, with the file's lock held."""
    cut_torn_line(out)  # an interrupted append: new records start on a line of their own
    done = {r["key"]: r for r in read_results(out) if "error" not in r}
    todo = [t for t in tasks if t.key not in done]
    with open(out, "a") as fh:
        futures = {executor.submit(run_task, t): t for t in todo}
        bar = tqdm(total=len(tasks), initial=len(tasks) - len(todo), desc="sweep", unit="tree", disable=not progress)
        with bar:
            for fut in as_completed(futures):
                task = futures[fut]
                try:
                    record = fut.result()
                    line = json.dumps(record, allow_nan=False)
                    done[task.key] = record
                except Exception as exc:  # one failed tree must not lose the others
                    record = {"key": task.key, "task": asdict(task), "error": f"{type(exc).__name__}: {exc}"}
                    line = json.dumps(record)
                fh.write(line + "\n")
                fh.flush()
                bar.update(1)
    return [done[t.key] for t in tasks if t.key in done]


@contextlib.contextmanager
def dask_executor(scheduler: str | None = None, n_workers: int | None = None) -> Iterator[Executor]:
    """A ``concurrent.futures`` executor on Dask: a new ``LocalCluster`` (default) or the scheduler at an address.

    The local cluster runs ``n_workers`` single-threaded worker processes (default: one a core); every
    tree uses its own generator, so the results do not depend on where a task runs.
    """
    import dask
    from distributed import Client, LocalCluster

    if scheduler is None:
        workers = n_workers or os.cpu_count() or 1
        with (
            # Dask's scratch folders (workers' and scheduler's) go with the cluster, not stay in /tmp.
            tempfile.TemporaryDirectory(prefix="tailkit-dask-") as scratch,
            dask.config.set({"temporary-directory": scratch}),
            LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                # The scheduler serves HTTP even without a dashboard, on 8787 unless told: any free port, so a
                # second Dask on the machine neither blocks it nor makes it warn.
                scheduler_kwargs={"dashboard_address": ":0"},
                local_directory=scratch,
            ) as cluster,
            Client(cluster) as client,
        ):
            yield client.get_executor()
    else:
        with Client(scheduler) as client:
            yield client.get_executor()


def _kind(plan: dict) -> str | None:
    """The paper's kind (`paper_kind`) of a plan as a record holds it, from its primitives ("U0", ...)."""
    return paper_kind([int(p[1]) for p in plan["primitives"]])


def fig8_frequencies(records: Sequence[dict]) -> dict[str, int]:
    """Over the Fig. 8 records: seeds whose plan is the paper's kind (`FIG8_KINDS`) for each alpha1
    ({"1e-05": k, ...}), and seeds whose regimes over alpha1 run in the paper's order ("order")."""
    recs = [r for r in records if r["task"]["figure"] == "fig8"]
    out = {f"{a1:g}": sum(_kind(r["plans"][f"{a1:g}"]) == kind for r in recs) for a1, kind in FIG8_KINDS.items()}
    out["order"] = sum(bool(r.get("paper_order")) for r in recs)
    return out


def fig12_frequencies(records: Sequence[dict]) -> dict[str, int]:
    """Over the Fig. 12 records: seeds where the three paths are distinct, Path-2 is less likely to collide
    than Path-1, Path-2's time lies between Path-1's and Path-3's, Path-3 is U1-only, and all four."""
    recs = [r for r in records if r["task"]["figure"] == "fig12"]
    out = dict.fromkeys(("distinct", "safer", "time_between", "path3_u1", "all"), 0)
    for r in recs:
        p1, p2, p3 = (r["plans"][k] for k in ("Path-1", "Path-2", "Path-3"))
        checks = {
            "distinct": len({tuple(p["nodes"]) for p in (p1, p2, p3)}) == 3,
            "safer": p2["collision_likelihood"] < p1["collision_likelihood"],
            "time_between": p1["time_s"] <= p2["time_s"] <= p3["time_s"],
            "path3_u1": set(p3["primitives"]) == {"U1"},
        }
        for k, v in checks.items():
            out[k] += bool(v)
        out["all"] += all(checks.values())
    return out


def fig8_regimes(records: Sequence[dict]) -> dict:
    """Over the Fig. 8 records that hold regime maps: how often each composition wins somewhere, and why U1 fails.

    Returns {"seeds": n, "wins_somewhere": {label: seeds}, "u1_vs_u2": [(allowed_s, actual_s), ...]}: at
    alpha1 = 1e-4 the time (s, as J1 counts it) by which the best U1-only plan may be slower than the best
    U2-only plan and still win (`tailkit.paper.regimes.time_allowance`), against how much slower it is.
    """
    recs = [r for r in records if r["task"]["figure"] == "fig8" and "regimes" in r]
    wins: Counter[str] = Counter()
    gaps = []
    for r in recs:
        wins.update({reg[2] for reg in r["regimes"]})
        best = r["best"]["0.0001"]
        if "U1" in best and "U2" in best:
            allowed = time_allowance(best, "U1", "U2", 1e-4)
            gaps.append((allowed, best["U1"]["time_s"] - best["U2"]["time_s"]))
    return {"seeds": len(recs), "wins_somewhere": dict(sorted(wins.items())), "u1_vs_u2": gaps}


def fig12_safety_trades(records: Sequence[dict]) -> dict[str, tuple[int, int, int, int]]:
    """Over the Fig. 12 records: how often raising alpha3 brings a safer, slower plan (`safety_trade`).

    Returns {take: (pairs trading, (seed, alpha1) pairs, seeds trading at alpha1 = 1e-4, seeds)}.
    """
    recs = [r for r in records if r["task"]["figure"] == "fig12" and "safety_trade" in r]
    out = {}
    for take in SAFETY_FROM:
        rows = [r["safety_trade"][take] for r in recs]
        pairs = sum(t["trades"] for row in rows for t in row.values())
        at = sum(row["0.0001"]["trades"] for row in rows if "0.0001" in row)
        out[take] = (pairs, sum(len(row) for row in rows), at, len(rows))
    return out


def goal_plan_medians(records: Sequence[dict], figure: str = "fig8") -> dict[str, float]:
    """The median over a figure's records of how many goal plans a tree holds of each kind
    (`tailkit.paper.regimes.goal_plan_census`)."""
    rows = [r["goal_plans"] for r in records if r["task"]["figure"] == figure and "goal_plans" in r]
    return {k: float(np.median([row[k] for row in rows])) for k in rows[0]} if rows else {}


#: The composition whose best plan `j2_shortfalls` prices at the Fig. 8 preferences of the mix and of U2.
SHORTFALL_COMPOSITIONS = {2e-4: "U1+U2", 3e-4: "U2"}


def j2_shortfalls(records: Sequence[dict]) -> dict[str, list[float]]:
    """Over the Fig. 8 records: by how much J2 the best plan of the paper's composition would have to fall to
    win, where the search chose a plan of another kind.

    For alpha1 = 2e-4 (the best "U1+U2" plan) and 3e-4 (the best "U2" plan) in `SHORTFALL_COMPOSITIONS`:
    {"0.0002": [(J_best - J_chosen) / alpha2, ...], ...}, one value a record whose plan there is not the
    paper's kind (`FIG8_KINDS`) and whose tree holds such a plan.
    """
    out: dict[str, list[float]] = {}
    for a1, label in SHORTFALL_COMPOSITIONS.items():
        key, gaps = f"{a1:g}", []
        for r in records:
            if r["task"]["figure"] != "fig8" or "best" not in r:
                continue
            chosen, best = r["plans"][key], r["best"][key].get(label)
            if _kind(chosen) != FIG8_KINDS[a1] and best is not None:
                gaps.append((best["J"] - chosen["costs"]["J"]) / (1.0 - a1))
        out[key] = gaps
    return out


def _seed_sets(records: Sequence[dict]) -> list[tuple[str, list[dict]]]:
    """The records split by `SEED_SETS` (and one set for any other seeds), the empty sets left out."""
    out = []
    for lo, hi in SEED_SETS:
        sub = [r for r in records if lo <= r["task"]["seed"] < hi]
        if sub:
            out.append((f"seeds {lo}-{hi - 1}", sub))
    rest = [r for r in records if not any(lo <= r["task"]["seed"] < hi for lo, hi in SEED_SETS)]
    if rest:
        out.append(("other seeds", rest))
    return out


def frequency_table(records: Sequence[dict]) -> str:
    """A Markdown table of `fig8_frequencies`, `fig12_frequencies`, the goal plans a tree holds and the
    safety trades, one column a seed set (`SEED_SETS`)."""
    sets = _seed_sets(records)
    header = "| figure | preference | paper's plan | " + " | ".join(name for name, _ in sets) + " |"
    lines = [header, "|---|---|---|" + "---|" * len(sets)]

    def row(figure: str, what: str, paper: str, cells: list[str]) -> None:
        lines.append(f"| {figure} | {what} | {paper} | " + " | ".join(cells) + " |")

    def count(figure: str, sub: list[dict]) -> int:
        return sum(r["task"]["figure"] == figure for r in sub)

    f8 = [(fig8_frequencies(sub), count("fig8", sub)) for _, sub in sets]
    targets = ("U0 only, 14-26", "U1 only, 8-16", "mix, >= 2 U2 and >= 1 U1", "U2 only, 3-5")
    paper = dict(zip(FIG8_ALPHA1, targets, strict=True))
    for a1 in FIG8_ALPHA1:
        row("Fig. 8", f"alpha1 = {a1:g}", paper[a1], [f"{f[f'{a1:g}']} / {n}" for f, n in f8])
    row("Fig. 8", "alpha1 from 1e-6 to 1e-2", "U0, U1, mix, U2 in order", [f"{f['order']} / {n}" for f, n in f8])
    f12 = [(fig12_frequencies(sub), count("fig12", sub)) for _, sub in sets]
    for name, what in (
        ("distinct", "Path-1, Path-2, Path-3 distinct"),
        ("safer", "Path-2 less likely to collide than Path-1"),
        ("time_between", "Path-2's time between Path-1's and Path-3's"),
        ("path3_u1", "Path-3 U1 only"),
        ("all", "all four"),
    ):
        row("Fig. 12", "Path-1/2/3", what, [f"{f[name]} / {n}" for f, n in f12])
    medians = [goal_plan_medians(sub) for _, sub in sets]
    if all(medians):
        for kind in (*PAPER_KINDS, "other"):
            cells = [f"{m[kind]:.0f} of {m['goal plans']:.0f}" for m in medians]
            row("Fig. 8", "goal plans a tree holds (median)", kind, cells)
    shortfalls = [j2_shortfalls(sub) for _, sub in sets]
    for a1, label in SHORTFALL_COMPOSITIONS.items():
        cells = [
            f"{np.median(g):.2f} ({min(g):.2f}-{max(g):.2f}) in {len(g)}" if (g := sf[f"{a1:g}"]) else "-"
            for sf in shortfalls
        ]
        row("Fig. 8", f"alpha1 = {a1:g}, where it misses", f"J2 the best {label} plan lacks (median)", cells)
    for take in SAFETY_FROM:
        trades = [fig12_safety_trades(sub)[take] for _, sub in sets]
        if any(t[1] for t in trades):
            row(
                "Fig. 12",
                f"raising alpha3 (weight from {take})",
                f"a safer (-{SAFER_BY:.0%}), slower plan",
                [f"{p} / {n} (seed, alpha1) pairs" for p, n, _, _ in trades],
            )
    return "\n".join(lines)


__all__ = [
    "FIG8_KINDS",
    "FIGURES",
    "SEED_SETS",
    "NEAREST_RULES",
    "SweepTask",
    "dask_executor",
    "fig8_frequencies",
    "fig8_regimes",
    "goal_plan_medians",
    "j2_shortfalls",
    "fig12_frequencies",
    "fig12_safety_trades",
    "frequency_table",
    "read_results",
    "run_sweep",
    "run_task",
    "sweep_tasks",
]
