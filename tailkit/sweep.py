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
from tailkit.planning.regimes import SAFER_BY, SAFETY_FROM, best_by_label, regime_map, safety_trade, time_allowance
from tailkit.planning.rrt import NEAREST_RULES, PlannerConfig, grow_tree
from tailkit.planning.search import GOAL_TERMS, Search
from tailkit.primitives import PrimitiveSet
from tailkit.provenance import stamp
from tailkit.storage import FolderLock, cut_torn_line, parse_json
from tailkit.validation import integer_at_least
from tailkit.world import World

FIGURES = ("fig8", "fig12")
#: The alpha1 values at which a Fig. 12 record measures what raising alpha3 does (`safety_trade`).
TRADE_ALPHA1 = tuple(float(a) for a in np.logspace(-6, -2.5, 15))
#: The paper's plan of each Fig. 8 preference: (the primitives it uses, its step count or None, the +- share).
FIG8_TARGETS = {1e-5: ({"U0"}, 20, 0.3), 1e-4: ({"U1"}, 12, 0.3), 2e-4: ({"U1", "U2"}, None, 0.0), 3e-4: ({"U2"}, 4, 0)}


@dataclass(frozen=True)
class SweepTask:
    """One tree of a sweep and the plans searched in it.

    Attributes:
        figure: "fig8" (open arena, the four alpha1 values) or "fig12" (obstacle, the three paths).
        seed: the tree's seed.
        n_nodes, n_particles: tree size.
        nearest: NEAREST rule (`tailkit.planning.rrt.NEAREST_RULES`).
        goal_term: J2's goal term (`tailkit.planning.search.GOAL_TERMS`).
    """

    figure: str
    seed: int
    n_nodes: int = 250_000
    n_particles: int = 64
    nearest: str = "plain"
    goal_term: str = "every"

    def __post_init__(self) -> None:
        if self.figure not in FIGURES:
            raise TailkitError(f"figure must be one of {FIGURES}, got {self.figure!r}")
        integer_at_least(self.seed, "seed", 0)
        PlannerConfig(n_nodes=self.n_nodes, n_particles=self.n_particles, nearest=self.nearest)  # validates
        if self.goal_term not in GOAL_TERMS:
            raise TailkitError(f"goal_term must be one of {GOAL_TERMS}, got {self.goal_term!r}")

    @property
    def key(self) -> str:
        """Identifies the task in a results file."""
        return f"{self.figure}/{self.nearest}/{self.goal_term}/{self.n_nodes}x{self.n_particles}/seed{self.seed}"


def sweep_tasks(
    figures: Iterable[str],
    seeds: Iterable[int],
    n_nodes: int = 250_000,
    n_particles: int = 64,
    nearest: str = "plain",
    goal_term: str = "every",
) -> list[SweepTask]:
    """Every figure x seed as a task."""
    return [SweepTask(f, int(s), n_nodes, n_particles, nearest, goal_term) for f in figures for s in seeds]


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
    search = Search(tree, GOAL, goal_term=task.goal_term)
    plans = {}
    for label, alpha in _preferences(task.figure).items():
        plan = search.plan(alpha)
        plans[label] = {
            "primitives": [p.name for p in plan.kinds],
            "counts": plan.counts,
            "nodes": plan.nodes.tolist(),
            "time_s": plan.time,
            "collision_likelihood": plan.collision_likelihood,
            "costs": plan.costs,
        }
    record: dict = {"key": task.key, "task": asdict(task), "plans": plans, "recorded": stamp()}
    if task.figure == "fig8":
        # Why a regime is missing: where each composition wins, and each composition's best plan.
        record["regimes"] = [[r.low, r.high, r.label] for r in regime_map(search)]
        record["best"] = {label: best_by_label(search, alpha) for label, alpha in _preferences("fig8").items()}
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


def _fig8_match(plan: dict, a1: float) -> bool:
    kinds, steps, share = FIG8_TARGETS[a1]
    used = {k for k, v in plan["counts"].items() if v > 0}
    if used != kinds:
        return False
    n = sum(plan["counts"].values())
    if a1 == 3e-4:
        return 3 <= n <= 5
    return steps is None or abs(n - steps) <= share * steps


def fig8_frequencies(records: Sequence[dict]) -> dict[str, int]:
    """Seeds (of the Fig. 8 records) whose plan is the paper's kind for each alpha1: {"1e-05": k, ...}."""
    recs = [r for r in records if r["task"]["figure"] == "fig8"]
    return {f"{a1:g}": sum(_fig8_match(r["plans"][f"{a1:g}"], a1) for r in recs) for a1 in FIG8_ALPHA1}


def fig12_frequencies(records: Sequence[dict]) -> dict[str, int]:
    """Seeds where Path-2 differs from Path-1, is safer, and takes a time between Path-1's and Path-3's."""
    recs = [r for r in records if r["task"]["figure"] == "fig12"]
    out = {"differs": 0, "safer": 0, "time_between": 0, "all": 0}
    for r in recs:
        p1, p2, p3 = (r["plans"][k] for k in ("Path-1", "Path-2", "Path-3"))
        differs = p1["nodes"] != p2["nodes"]
        safer = p2["collision_likelihood"] < p1["collision_likelihood"]
        between = p1["time_s"] <= p2["time_s"] <= p3["time_s"]
        for k, v in (("differs", differs), ("safer", safer), ("time_between", between)):
            out[k] += bool(v)
        out["all"] += bool(differs and safer and between)
    return out


def fig8_regimes(records: Sequence[dict]) -> dict:
    """Over the Fig. 8 records that hold regime maps: how often each composition wins somewhere, and why U1 fails.

    Returns {"seeds": n, "wins_somewhere": {label: seeds}, "u1_vs_u2": [(allowed_s, actual_s), ...]}: at
    alpha1 = 1e-4 the time (s) by which the best U1-only plan may be slower than the best U2-only plan and
    still win (`tailkit.planning.regimes.time_allowance`), against how much slower it is (seeds holding both).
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


def frequency_table(records: Sequence[dict]) -> str:
    """A Markdown table of `fig8_frequencies` and `fig12_frequencies`."""
    n8 = sum(r["task"]["figure"] == "fig8" for r in records)
    n12 = sum(r["task"]["figure"] == "fig12" for r in records)
    lines = ["| figure | preference | paper's plan | seeds matching |", "|---|---|---|---|"]
    paper = {1e-5: "U0 only, 20 +- 30 %", 1e-4: "U1 only, 12 +- 30 %", 2e-4: "U1/U2 mix", 3e-4: "U2 only, 3-5"}
    for a1, k in zip(FIG8_ALPHA1, fig8_frequencies(records).values(), strict=True):
        lines.append(f"| Fig. 8 | alpha1 = {a1:g} | {paper[a1]} | {k} / {n8} |")
    f12 = fig12_frequencies(records)
    for name, what in (
        ("differs", "Path-2 differs from Path-1"),
        ("safer", "lower collision likelihood"),
        ("time_between", "time between Path-1 and Path-3"),
        ("all", "all three"),
    ):
        lines.append(f"| Fig. 12 | Path-2 | {what} | {f12[name]} / {n12} |")
    for take, (pairs, n_pairs, at, seeds) in fig12_safety_trades(records).items():
        if n_pairs:
            lines.append(
                f"| Fig. 12 | raising alpha3 (weight from {take}) | a safer (-{SAFER_BY:.0%}), slower plan | "
                f"{pairs} / {n_pairs} (seed, alpha1) pairs; at alpha1 = 1e-4 {at} / {seeds} seeds |"
            )
    reg = fig8_regimes(records)
    if reg["seeds"]:
        for label, k in reg["wins_somewhere"].items():
            lines.append(f"| Fig. 8 | some alpha1 in [1e-6, 1e-2] | {label} is the optimum | {k} / {reg['seeds']} |")
        if reg["u1_vs_u2"]:
            allowed, actual = np.median(np.array(reg["u1_vs_u2"]), axis=0)
            lines.append(
                f"| Fig. 8 | alpha1 = 0.0001 | U1 only beats U2 only if <= {allowed:.0f} s slower (median) | "
                f"it is {actual:.0f} s slower |"
            )
    return "\n".join(lines)


__all__ = [
    "FIGURES",
    "NEAREST_RULES",
    "SweepTask",
    "dask_executor",
    "fig8_frequencies",
    "fig8_regimes",
    "fig12_frequencies",
    "fig12_safety_trades",
    "frequency_table",
    "read_results",
    "run_sweep",
    "run_task",
    "sweep_tasks",
]
