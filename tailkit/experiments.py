"""The experiments of Kim & Shell, Sec. VI-C, with the simulated robot (Figs. 9-12).

* Fig. 9-11: from X_S = (-1 m, 1 m, 0) to X_G = (1 m, -1 m, pi), clockwise primitives, four preferences
  x three planners (`tailkit.execution.PLANNERS`) x 10 trials. The paper's four columns are U0-only,
  U1-only, U1 + U2 and U2-only plans, which its 250,000-vertex tree gave for alpha1 = 1e-5, 1e-4, 2e-4,
  3e-4. With the models fitted to the simulated robot, the calibrated U1 (about 0.14 m a step at U0's
  pace) is never the cheapest choice in a tree of all three primitives, so those alphas give only U0- and
  U2-plans there. To compare the planners on each of the paper's kinds of plan, a preference here is the
  paper's alpha together with the primitives its column used (`COLUMN_PRIMITIVES`): its tree holds only those.
* Fig. 12: the obstacle scenario (`tailkit.world.World.fig12`), the paper's three preferences Path-1..3 on
  one tree of all three primitives, each planner x 10 trials; collisions and arrivals (within 0.30 m)
  counted.

Trials run in parallel processes through any `concurrent.futures.Executor` (default a local
``ProcessPoolExecutor``); a cluster's executor can take its place. Each trial is a picklable `Trial`;
`run_trial` is a top-level function. Same seeds, same results. Units: m, s, rad.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterable, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike
from tqdm.auto import tqdm

from tailkit import paper
from tailkit.errors import TailkitError
from tailkit.execution import (
    PLANNERS,
    ClosedLoopSettings,
    ExecutionInterrupted,
    ExecutionResult,
    execute_plan,
    final_error,
)
from tailkit.motion_models import Primitive
from tailkit.planning.rrt import PlannerConfig, grow_tree
from tailkit.planning.search import Plan, Search
from tailkit.primitives import PrimitiveSet
from tailkit.sim.robot import SimulatedRobot
from tailkit.world import World

#: The primitives each Fig. 9 column's tree may use (its alpha is `tailkit.paper.FIG9_PREFERENCES`).
COLUMN_PRIMITIVES: dict[str, tuple[Primitive, ...]] = {
    "U0-only": (Primitive.U0,),
    "U1-only": (Primitive.U1,),
    "U1+U2": (Primitive.U1, Primitive.U2),
    "U2-only": (Primitive.U2,),
}


@dataclass(frozen=True, eq=False)
class Trial:
    """One execution of one plan: everything a worker process needs (picklable)."""

    scenario: str
    preference: str
    planner: str
    seed: int
    plan: Plan
    primitive_set: PrimitiveSet
    world: World
    replan_config: PlannerConfig
    settings: ClosedLoopSettings
    robot_start: tuple[float, float, float] = paper.ROBOT_START
    goal: tuple[float, float, float] = paper.GOAL


@dataclass(frozen=True)
class TrialResult:
    """What one trial gave (JSON-ready).

    Attributes:
        final: true final object pose (x, y, theta); error: its distance to the goal (m).
        time: execution time of all primitives (s); steps: primitives executed; counts: by primitive.
        replans: new plans made; planning_time: their wall-clock seconds.
        collided: whether the object or robot hit a wall or obstacle; wall_time: the trial's own seconds.
        failure: None, or why the trial stopped part-way (its numbers are then those of the partial run)
            or could not run (its numbers are NaN).
    """

    scenario: str
    preference: str
    planner: str
    seed: int
    final: tuple[float, float, float]
    error: float
    time: float
    steps: int
    counts: dict[str, int]
    replans: int
    planning_time: float
    collided: bool
    wall_time: float
    failure: str | None = None

    @classmethod
    def of(cls, trial: Trial, **numbers: object) -> TrialResult:
        """The result of ``trial``: its labels, with the measured ``numbers`` by field name."""
        return cls(trial.scenario, trial.preference, trial.planner, trial.seed, **numbers)  # type: ignore[arg-type]


def _rng(trial: Trial, stream: int) -> np.random.Generator:
    """Generator ``stream`` of a trial: 0 for the tracker, 1 for the replanning trees."""
    return np.random.default_rng(np.random.SeedSequence(trial.seed).spawn(2)[stream])


def trial_robot(trial: Trial) -> SimulatedRobot:
    """A fresh simulated robot for ``trial``, its tracker seeded from ``trial.seed``."""
    tracker = _rng(trial, 0)
    return SimulatedRobot(trial.world, trial.plan.states[0], trial.robot_start, tracker, trial.primitive_set)


def execute_trial(trial: Trial, robot: SimulatedRobot) -> ExecutionResult:
    """Execute ``trial``'s plan on ``robot`` (replanning trees seeded from ``trial.seed``)."""
    planner_rng = _rng(trial, 1)
    return execute_plan(
        robot,
        trial.plan,
        trial.primitive_set,
        trial.planner,
        trial.world,
        planner_rng,
        trial.settings,
        replan_config=trial.replan_config,
        goal=trial.goal,
    )


def run_trial(trial: Trial) -> TrialResult:
    """Execute one trial on a fresh simulated robot; a failure part-way is recorded in ``failure``."""
    t0 = time.perf_counter()
    robot = trial_robot(trial)
    try:
        result, failure = execute_trial(trial, robot), None
    except ExecutionInterrupted as exc:
        result, failure = exc.result, str(exc)
    final = robot.scene.object_pose
    return TrialResult.of(
        trial,
        final=tuple(float(v) for v in final),
        error=final_error(result, final),
        time=result.time,
        steps=len(result.steps),
        counts=result.counts,
        replans=result.replans,
        planning_time=result.planning_time,
        collided=any(r.collided for r in robot.runs),
        wall_time=time.perf_counter() - t0,
        failure=failure,
    )


def _failed(trial: Trial, exc: BaseException) -> TrialResult:
    """The result of a trial that could not run at all (NaN numbers, the error in ``failure``)."""
    nan = float("nan")
    return TrialResult.of(
        trial,
        final=(nan, nan, nan),
        error=nan,
        time=nan,
        steps=0,
        counts={},
        replans=0,
        planning_time=0.0,
        collided=False,
        wall_time=0.0,
        failure=f"{type(exc).__name__}: {exc}",
    )


def run_trials(
    trials: Sequence[Trial], executor: Executor | None = None, max_workers: int | None = None, progress: bool = True
) -> list[TrialResult]:
    """Run trials in parallel through ``executor`` (default: a process pool of ``max_workers``); results in order."""
    trials = list(trials)
    if not trials:
        return []
    own = executor is None
    pool = executor or ProcessPoolExecutor(max_workers=max_workers or min(os.cpu_count() or 1, len(trials)))
    try:
        futures = {pool.submit(run_trial, t): i for i, t in enumerate(trials)}
        out: list[TrialResult | None] = [None] * len(trials)
        for fut in tqdm(as_completed(futures), total=len(futures), desc="trials", unit="trial", disable=not progress):
            i = futures[fut]
            try:
                out[i] = fut.result()
            except Exception as exc:  # one broken trial (or worker) must not lose the others
                out[i] = _failed(trials[i], exc)
    finally:
        if own:
            pool.shutdown(cancel_futures=True)
    return out  # type: ignore[return-value]


def make_plan(
    primitive_set: PrimitiveSet,
    alpha: tuple[float, float, float],
    world: World,
    config: PlannerConfig,
    seed: int,
    start: ArrayLike = paper.START,
    goal: ArrayLike = paper.GOAL,
    robot_start: ArrayLike = paper.ROBOT_START,
    progress: bool = True,
) -> Plan:
    """Grow a tree from the object pose ``start`` (3,) and search the plan to ``goal`` (3,) for ``alpha``;
    the robot starts at ``robot_start`` (3,). Poses in m, m, rad."""
    return make_search(primitive_set, world, config, seed, start, goal, robot_start, progress).plan(alpha)


def make_search(
    primitive_set: PrimitiveSet,
    world: World,
    config: PlannerConfig,
    seed: int,
    start: ArrayLike = paper.START,
    goal: ArrayLike = paper.GOAL,
    robot_start: ArrayLike = paper.ROBOT_START,
    progress: bool = True,
) -> Search:
    """A `Search` to ``goal`` on a tree grown from ``start`` with seed ``seed`` (for plans of several alphas)."""
    tree = grow_tree(
        start, world, primitive_set, config, np.random.default_rng(seed), robot_start=robot_start, progress=progress
    )
    return Search(tree, goal)


def _expand(
    scenario: str,
    plans: dict[str, tuple[Plan, PlannerConfig]],
    primitive_set: PrimitiveSet,
    world: World,
    planners: list[str],
    trials: int,
    seed: int,
    settings: ClosedLoopSettings | None,
) -> list[Trial]:
    """Every plan x planner x trial as a `Trial` (trial t of every case has the same seed)."""
    settings = settings or ClosedLoopSettings()
    return [
        Trial(scenario, label, planner, seed * 1000 + t, plan, primitive_set, world, config, settings)
        for label, (plan, config) in plans.items()
        for planner in planners
        for t in range(trials)
    ]


def fig9_trials(
    primitive_set: PrimitiveSet,
    n_nodes: int = 250_000,
    trials: int = paper.TRIALS,
    seed: int = 0,
    planners: Iterable[str] = PLANNERS,
    settings: ClosedLoopSettings | None = None,
    progress: bool = True,
) -> list[Trial]:
    """The trials of Figs. 9-11: each preference's plan (its own tree) x planners x ``trials``."""
    planners = _check_planners(planners)
    plans = {}
    for k, (label, alpha) in enumerate(paper.FIG9_PREFERENCES.items()):
        prims = COLUMN_PRIMITIVES[label]
        config = PlannerConfig(n_nodes=n_nodes, allowed=prims, directions=(-1,))
        plans[label] = (make_plan(primitive_set, alpha, World.paper(), config, seed + k, progress=progress), config)
    return _expand("open", plans, primitive_set, World.paper(), planners, trials, seed, settings)


def fig12_trials(
    primitive_set: PrimitiveSet,
    n_nodes: int = 250_000,
    trials: int = paper.TRIALS,
    seed: int = 0,
    planners: Iterable[str] = PLANNERS,
    settings: ClosedLoopSettings | None = None,
    progress: bool = True,
) -> list[Trial]:
    """The trials of Fig. 12: one tree in the obstacle world, the three paths x planners x ``trials``."""
    planners = _check_planners(planners)
    world = World.fig12()
    config = PlannerConfig(n_nodes=n_nodes, directions=(-1,))
    search = make_search(primitive_set, world, config, seed, progress=progress)
    plans = {label: (search.plan(alpha), config) for label, alpha in paper.FIG12_PREFERENCES.items()}
    return _expand("obstacle", plans, primitive_set, world, planners, trials, seed, settings)


def _check_planners(planners: Iterable[str]) -> list[str]:
    out = list(planners)
    bad = [p for p in out if p not in PLANNERS]
    if bad or not out:
        raise TailkitError(f"planners must be a non-empty selection of {PLANNERS}, got {out!r}")
    return out


@dataclass(frozen=True)
class Summary:
    """Trials of one (scenario, preference, planner) summarized.

    Attributes:
        n: trials in the numbers (trials that could not run at all are only counted in ``failures``).
        precision: RMS distance of the final positions from their mean (m): how consistent the trials are.
        accuracy: distance of the mean final position from the goal (m).
        mean_error, min_error, max_error: distances of the final positions from the goal (m), as Fig. 11(b).
        time_mean, time_std: execution time (s); predicted_time: the plan's predicted time (s).
        collisions: trials in which the object or robot hit a wall or obstacle; predicted_collision: the
            plan's collision likelihood (J3 of its edges combined), for comparison.
        arrivals: trials ending within `tailkit.paper.ARRIVAL_RADIUS` of the goal.
        replans: mean number of new plans a trial.
        failures: trials that failed (see `TrialResult.failure`).
    """

    scenario: str
    preference: str
    planner: str
    n: int
    precision: float
    accuracy: float
    mean_error: float
    min_error: float
    max_error: float
    time_mean: float
    time_std: float
    predicted_time: float
    collisions: int
    arrivals: int
    replans: float
    predicted_collision: float = float("nan")
    failures: int = 0


def summarize(trials: Sequence[Trial], results: Sequence[TrialResult]) -> list[Summary]:
    """One `Summary` per (scenario, preference, planner), in the order they first appear.

    Distances are from each trial's goal. Trials that could not run at all (NaN results) are left out of
    the numbers and counted in ``failures``, as are trials that stopped part-way (those keep their numbers).
    """
    if len(trials) != len(results):
        raise TailkitError(f"{len(trials)} trials but {len(results)} results")
    groups: dict[tuple[str, str, str], list[int]] = {}
    for i, r in enumerate(results):
        groups.setdefault((r.scenario, r.preference, r.planner), []).append(i)
    out = []
    for (scenario, pref, planner), every in groups.items():
        failures = sum(results[i].failure is not None for i in every)
        idx = [i for i in every if np.all(np.isfinite(results[i].final))] or every
        g = np.asarray(trials[idx[0]].goal, dtype=float)
        final = np.array([results[i].final for i in idx])[:, :2]
        err = np.hypot(*(final - g[:2]).T)
        times = np.array([results[i].time for i in idx])
        mean = final.mean(axis=0)
        out.append(
            Summary(
                scenario,
                pref,
                planner,
                len(idx),
                float(np.sqrt(np.mean(np.sum((final - mean) ** 2, axis=1)))),
                float(np.hypot(*(mean - g[:2]))),
                float(err.mean()),
                float(err.min()),
                float(err.max()),
                float(times.mean()),
                float(times.std()),
                float(trials[idx[0]].plan.time),
                int(sum(results[i].collided for i in idx)),
                int(np.sum(err <= paper.ARRIVAL_RADIUS)),
                float(np.mean([results[i].replans for i in idx])),
                float(trials[idx[0]].plan.collision_likelihood),
                failures,
            )
        )
    return out


def summary_table(summaries: Sequence[Summary]) -> str:
    """A plain-text table of summaries (m and s)."""
    head = (
        f"{'scenario':9s} {'preference':10s} {'planner':10s} {'n':>3s} {'precision':>9s} {'accuracy':>8s} "
        f"{'err mean':>8s} {'min':>6s} {'max':>6s} {'time':>7s} {'+-':>5s} {'plan t':>6s} {'coll':>4s} "
        f"{'arr':>3s} {'replans':>7s} {'p(coll)':>7s}"
    )
    rows = [
        f"{s.scenario:9s} {s.preference:10s} {s.planner:10s} {s.n:3d} {s.precision:9.3f} {s.accuracy:8.3f} "
        f"{s.mean_error:8.3f} {s.min_error:6.3f} {s.max_error:6.3f} {s.time_mean:7.1f} {s.time_std:5.1f} "
        f"{s.predicted_time:6.1f} {s.collisions:4d} {s.arrivals:3d} {s.replans:7.1f} {s.predicted_collision:7.2f}"
        for s in summaries
    ]
    return "\n".join([head, *rows])


def results_to_dict(summaries: Sequence[Summary], results: Sequence[TrialResult]) -> dict:
    """JSON-ready record of an experiment."""
    return {"units": "m, s, rad", "summaries": [asdict(s) for s in summaries], "trials": [asdict(r) for r in results]}
