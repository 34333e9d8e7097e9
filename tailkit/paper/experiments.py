"""The experiments of Kim & Shell, Sec. VI-C, with the simulated robot (Figs. 9-12).

* Fig. 9-11: from X_S = (-1 m, 1 m, 0) to X_G = (1 m, -1 m, pi), clockwise primitives, four preferences
  x three planners (`tailkit.execution.PLANNERS`) x 10 trials. As in the paper, the preferences are the
  alphas of Fig. 8 (`tailkit.paper.FIG9_PREFERENCES`) searched in one 250,000-vertex tree of all three
  primitives; the *simple* planner executes the plan of a simple-mode tree grown with the same seed, the
  other two the plan of the adjustable tree (Sec. VI-B). A column whose kind of plan (U0-only, U1-only,
  U1 + U2, U2-only: `COLUMN_PRIMITIVES`) that tree does not give is planned in a tree of only its
  primitives (`fig9_trials` prints which and why). That restriction stands in for the paper's tree giving
  the column's kind; it is not the preference. Replanning searches by the preference, as the paper's
  replanning phase does ("those preferences can be effective with the adjustable + replanning planner"),
  so its trees hold all three primitives (``replan_config``) in every column.
* Fig. 12: the obstacle scenario (`tailkit.world.World.fig12`), the paper's three preferences Path-1..3 on
  one tree of all three primitives (a simple-mode tree for the simple planner), each planner x 10 trials;
  collisions and arrivals (within 0.30 m) counted.
* Other shapes (Sec. VI-D, `shape_trials`): Fig. 9's U1 + U2 column (and its U1-only column, which uses
  the wrap) with the adjustable planner for each object shape, planned with that shape's fitted models
  and executed with that object. A trial's shape is its models' (``Trial.shape``); results and summaries
  carry it.

The trees and searches use the planner's defaults (`PlannerConfig`, `Search`), the readings chosen to
reproduce Fig. 8's plan kinds (docs: decisions). Trials run in parallel processes through
any `concurrent.futures.Executor` (default a local ``ProcessPoolExecutor``; a Dask client's
``get_executor()`` takes its place). Each trial is a picklable `Trial`; `run_trial` is a top-level function.
Same seeds, same results. Units: m, s, rad.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterable, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, replace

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

#: Closed-loop settings of the trials. Replanning after every motion (Sec. VI-B) grows one tree a motion, so
#: the replanning trees are small: 5,000 vertices x 16 particles (about 0.5 s each; at the default 20,000 x 32
#: a 30-step U0 trial took 50-90 s on 2 cores, too long for 10 trials a case).
SETTINGS = ClosedLoopSettings(replan_nodes=5_000, replan_particles=16)
#: The primitives of each Fig. 9 column's kind of plan (its alpha is `tailkit.paper.FIG9_PREFERENCES`).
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

    @property
    def shape(self) -> str:
        """The object moved: the one the plan's models were calibrated with."""
        return self.primitive_set.models.shape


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
        shape: the object moved (records written before shapes were calibrated are the cylinder's).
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
    shape: str = "cylinder"

    @classmethod
    def of(cls, trial: Trial, **numbers: object) -> TrialResult:
        """The result of ``trial``: its labels, with the measured ``numbers`` by field name."""
        labels = (trial.scenario, trial.preference, trial.planner, trial.seed)
        return cls(*labels, **numbers, shape=trial.shape)  # type: ignore[arg-type]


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
    """A `Search` to ``goal`` (3,) on a tree grown from the object pose ``start`` (3,) with seed ``seed``, the
    robot at ``robot_start`` (3,) (for plans of several alphas). Poses in m, m, rad."""
    tree = grow_tree(
        start, world, primitive_set, config, np.random.default_rng(seed), robot_start=robot_start, progress=progress
    )
    return Search(tree, goal)


def make_plan(
    primitive_set: PrimitiveSet,
    alpha: ArrayLike,
    world: World,
    config: PlannerConfig,
    seed: int,
    start: ArrayLike = paper.START,
    goal: ArrayLike = paper.GOAL,
    robot_start: ArrayLike = paper.ROBOT_START,
    progress: bool = True,
) -> Plan:
    """The plan for ``alpha`` of `make_search`'s tree."""
    return make_search(primitive_set, world, config, seed, start, goal, robot_start, progress).plan(alpha)


def _is_kind(plan: Plan, allowed: tuple[Primitive, ...]) -> bool:
    """Whether a plan is of a column's kind: only its primitives, each of them used."""
    return set(plan.kinds) == set(allowed)


def _expand(
    scenario: str,
    plans: dict[str, dict[str, Plan]],
    config: PlannerConfig,
    primitive_set: PrimitiveSet,
    world: World,
    trials: int,
    seed: int,
    settings: ClosedLoopSettings | None,
) -> list[Trial]:
    """Every preference x planner x trial as a `Trial` (trial t of every case has the same seed);
    ``plans[label][planner]`` is the plan that planner executes, ``config`` the trees replanning grows."""
    settings = settings or SETTINGS
    replan = replace(config, mode="adjustable")
    return [
        Trial(scenario, label, planner, seed * 1000 + t, plan, primitive_set, world, replan, settings)
        for label, by_planner in plans.items()
        for planner, plan in by_planner.items()
        for t in range(trials)
    ]


def _plans_by_planner(
    primitive_set: PrimitiveSet,
    world: World,
    config: PlannerConfig,
    seed: int,
    preferences: dict[str, tuple[float, float, float]],
    planners: list[str],
    progress: bool,
) -> dict[str, dict[str, Plan]]:
    """Each preference's plan for each planner: simple from a simple-mode tree, the others from the
    adjustable tree (both grown with ``seed``)."""
    searches = {
        mode: make_search(primitive_set, world, replace(config, mode=mode), seed, progress=progress)
        for mode in dict.fromkeys("simple" if p == "simple" else "adjustable" for p in planners)
    }
    return {
        label: {p: searches["simple" if p == "simple" else "adjustable"].plan(alpha) for p in planners}
        for label, alpha in preferences.items()
    }


def fig9_trials(
    primitive_set: PrimitiveSet,
    n_nodes: int = 250_000,
    trials: int = paper.TRIALS,
    seed: int = 0,
    planners: Iterable[str] = PLANNERS,
    settings: ClosedLoopSettings | None = None,
    progress: bool = True,
    columns: Iterable[str] = tuple(paper.FIG9_PREFERENCES),
) -> list[Trial]:
    """The trials of Figs. 9-11: the Fig. 8 preferences in one tree of all three primitives x planners x
    ``trials``; a column whose kind of plan that tree cannot give is planned in a tree of its primitives,
    and replanning still grows trees of all three (the module docstring).
    ``columns`` selects Fig. 9's columns (labels of `tailkit.paper.FIG9_PREFERENCES`); a column's trees have
    the same seeds whichever others are selected."""
    planners = _check_planners(planners)
    chosen = list(columns)
    bad = [c for c in chosen if c not in paper.FIG9_PREFERENCES]
    if bad or not chosen:
        raise TailkitError(f"columns must be a non-empty selection of {tuple(paper.FIG9_PREFERENCES)}, got {chosen!r}")
    preferences = {label: a for label, a in paper.FIG9_PREFERENCES.items() if label in chosen}
    world = World.paper()
    config = PlannerConfig(n_nodes=n_nodes, directions=paper.DIRECTIONS)
    plans = _plans_by_planner(primitive_set, world, config, seed, preferences, planners, progress)
    for k, (label, alpha) in enumerate(paper.FIG9_PREFERENCES.items()):
        if label not in preferences:
            continue
        allowed = COLUMN_PRIMITIVES[label]
        if all(_is_kind(plan, allowed) for plan in plans[label].values()):
            continue
        got = {p: dict(plan.counts) for p, plan in plans[label].items()}
        print(f"{label}: the tree of all three primitives gives {got}; planning it in a tree of {allowed} only")
        own = replace(config, allowed=allowed)
        plans[label] = _plans_by_planner(primitive_set, world, own, seed + 1 + k, {label: alpha}, planners, progress)[
            label
        ]
    return _expand("open", plans, config, primitive_set, world, trials, seed, settings)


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
    config = PlannerConfig(n_nodes=n_nodes, directions=paper.DIRECTIONS)
    plans = _plans_by_planner(primitive_set, world, config, seed, paper.FIG12_PREFERENCES, planners, progress)
    return _expand("obstacle", plans, config, primitive_set, world, trials, seed, settings)


#: The shape experiment's cases (Sec. VI-D beside Fig. 9): Fig. 9 columns and the planner. The U1 + U2
#: column's plans are strikes with the simulated robot's models (measured: 5-6 U2 for every shape), so the
#: U1-only column is run too: it is the one that shows what the wrap does with each shape.
SHAPE_COLUMNS, SHAPE_PLANNER = ("U1-only", "U1+U2"), "adjustable"  # in Fig. 9's order


def shape_trials(
    primitive_sets: Sequence[PrimitiveSet],
    n_nodes: int = 250_000,
    trials: int = paper.TRIALS,
    seed: int = 0,
    settings: ClosedLoopSettings | None = None,
    progress: bool = True,
    columns: Sequence[str] = SHAPE_COLUMNS,
) -> list[Trial]:
    """Fig. 9's ``columns`` with the adjustable planner (`fig9_trials`) for each primitive set, i.e. each
    object shape with its own fitted models (``primitive_set.models.shape``), from the paper's start to its
    goal; the same seeds for every shape."""
    shapes = [ps.models.shape for ps in primitive_sets]
    if not shapes or len(set(shapes)) != len(shapes):
        raise TailkitError(f"shape_trials needs primitive sets of distinct shapes, got {shapes}")
    return [
        t
        for ps in primitive_sets
        for t in fig9_trials(ps, n_nodes, trials, seed, (SHAPE_PLANNER,), settings, progress, columns)
    ]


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
        shape: the object moved.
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
    shape: str = "cylinder"


def summarize(trials: Sequence[Trial], results: Sequence[TrialResult]) -> list[Summary]:
    """One `Summary` per (scenario, shape, preference, planner), in the order they first appear.

    Distances are from each trial's goal. Trials that could not run at all (NaN results) are left out of
    the numbers and counted in ``failures``, as are trials that stopped part-way (those keep their numbers).
    """
    if len(trials) != len(results):
        raise TailkitError(f"{len(trials)} trials but {len(results)} results")
    groups: dict[tuple[str, str, str, str], list[int]] = {}
    for i, r in enumerate(results):
        groups.setdefault((r.scenario, r.shape, r.preference, r.planner), []).append(i)
    out = []
    for (scenario, shape, pref, planner), every in groups.items():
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
                shape,
            )
        )
    return out


def summary_table(summaries: Sequence[Summary]) -> str:
    """A plain-text table of summaries (m and s)."""
    head = (
        f"{'scenario':9s} {'shape':8s} {'preference':10s} {'planner':10s} {'n':>3s} {'precision':>9s} {'accuracy':>8s} "
        f"{'err mean':>8s} {'min':>6s} {'max':>6s} {'time':>7s} {'+-':>5s} {'plan t':>6s} {'coll':>4s} "
        f"{'arr':>3s} {'replans':>7s} {'p(coll)':>7s}"
    )
    rows = [
        f"{s.scenario:9s} {s.shape:8s} {s.preference:10s} {s.planner:10s} {s.n:3d} {s.precision:9.3f} "
        f"{s.accuracy:8.3f} {s.mean_error:8.3f} {s.min_error:6.3f} {s.max_error:6.3f} {s.time_mean:7.1f} "
        f"{s.time_std:5.1f} {s.predicted_time:6.1f} {s.collisions:4d} {s.arrivals:3d} {s.replans:7.1f} "
        f"{s.predicted_collision:7.2f}"
        for s in summaries
    ]
    return "\n".join([head, *rows])


def results_to_dict(summaries: Sequence[Summary], results: Sequence[TrialResult]) -> dict:
    """JSON-ready record of an experiment."""
    return {"units": "m, s, rad", "summaries": [asdict(s) for s in summaries], "trials": [asdict(r) for r in results]}


#: A U0 run "stalls" when the object moves less than this (m): the wound chain slipped off it.
STALL_DISTANCE = 0.02


def shape_record(trials: Sequence[Trial], results: Sequence[TrialResult], directory: str | None = None) -> dict:
    """JSON-ready record of `shape_trials` with what explains it, shape by shape (Sec. VI-D):

    * ``summaries``, ``trials`` (`results_to_dict`) and ``plans``: each shape's plan of each column (counts,
      predicted s);
    * ``models``: each shape's fitted models (`tailkit.calibration.model_summary`, U0 at the largest d);
    * ``u0``: each shape's U0 fit (offset + gain d) beside Eq. 8's gain (1, 0, 2/r), the share of its U0
      runs that stalled (`STALL_DISTANCE`) and their number;
    * ``free_body``: the laid-tail drag of Fig. 3 round each shape (`tailkit.sim.free_body`): the phase-1
      travel ratio (0.5), the slip onset against the capstan L_min, the turn rate against Eq. 8's 2/r;
    * ``slip_sweep``: the cylinder's and the square's slip onsets over `tailkit.sim.free_body.SWEEP`.

    Models and U0 runs are read from ``directory`` (default the data folder).
    """
    from tailkit.calibration import model_summary, read_runs
    from tailkit.datafiles import data_dir
    from tailkit.sim.calibration_runs import runs_file
    from tailkit.sim.free_body import pulley_experiment, slip_sweep
    from tailkit.sim.robot import load_sim_models, models_file
    from tailkit.sim.scene import SimConfig

    folder = data_dir() if directory is None else directory
    shapes = list(dict.fromkeys(t.shape for t in trials))
    record = results_to_dict(summarize(trials, results), results)
    record["plans"] = {s: {} for s in shapes}
    for t in trials:  # the trials of a case share its plan
        record["plans"][t.shape][t.preference] = {"counts": t.plan.counts, "predicted_time": t.plan.time}
    record.update(models={}, u0={}, free_body={}, slip_sweep={})
    for s in shapes:
        models = load_sim_models(models_file(folder, s), s)
        system = models.u0.system
        runs = read_runs(runs_file(folder, "U0", s), system)
        record["models"][s] = model_summary(models)
        record["u0"][s] = {
            "gain": models.u0.gain.tolist(),  # type: ignore[union-attr]
            "offset": models.u0.offset.tolist(),  # type: ignore[union-attr]
            "eq8_gain": [1.0, 0.0, 2.0 / system.r],
            "stalled": float(np.mean(np.hypot(*runs.object_delta[:, :2].T) < STALL_DISTANCE)),
            "runs": len(runs),
        }
        run = pulley_experiment(system, SimConfig(object_shape=s))
        record["free_body"][s] = {
            "pulley": run.ratio(),
            "slip_onset": run.slip_onset(),
            "l_min": run.l_min,
            "turn_rate": run.turn_rate(),
            "eq8_turn_rate": 2.0 / system.r,
        }
    for s in ("cylinder", "square"):
        record["slip_sweep"][s] = slip_sweep(config=SimConfig(object_shape=s))
    return record


def shape_table(record: dict) -> str:
    """Plain-text tables of a `shape_record`: the trials by shape, the fitted models, U0 and the free body."""
    rows = [
        f"{'shape':9s} {'column':8s} {'plan':14s} {'err mean':>8s} {'min':>6s} {'max':>6s} {'arr':>3s} "
        f"{'time':>6s} {'plan t':>6s}"
    ]
    for s in record["summaries"]:
        plan = record["plans"][s["shape"]][s["preference"]]
        counts = ", ".join(f"{k} {v}" for k, v in plan["counts"].items() if v)
        rows.append(
            f"{s['shape']:9s} {s['preference']:8s} {counts:14s} {s['mean_error']:8.3f} {s['min_error']:6.3f} "
            f"{s['max_error']:6.3f} {s['arrivals']:3d} {s['time_mean']:6.1f} {s['predicted_time']:6.1f}"
        )
    rows += ["", f"{'shape':9s} {'':4s} {'dx':>7s} {'dy':>7s} {'dth':>7s} {'sd dx':>6s} {'sd dy':>6s} {'sd dth':>6s}"]
    for p in Primitive:
        for shape, m in record["models"].items():
            (mx, my, mt), (sx, sy, st) = m[p.name]["mean"], m[p.name]["sd"]
            rows.append(f"{shape:9s} {p.name:4s} {mx:7.3f} {my:7.3f} {mt:7.2f} {sx:6.3f} {sy:6.3f} {st:6.2f}")
    rows += [
        "",
        f"{'shape':9s} {'U0 gain dx':>10s} {'dth/d':>7s} {'offset':>7s} {'stalled':>7s}   {'pulley':>6s} "
        f"{'slip':>6s} {'L_min':>6s} {'turn':>6s} {'Eq. 8':>6s}",
    ]
    for shape, u in record["u0"].items():
        f = record["free_body"][shape]
        rows.append(
            f"{shape:9s} {u['gain'][0]:10.2f} {u['gain'][2]:7.1f} {u['offset'][0]:7.3f} {u['stalled']:7.2f}   "
            f"{f['pulley']:6.3f} {f['slip_onset']:6.3f} {f['l_min']:6.3f} {f['turn_rate']:6.1f} "
            f"{f['eq8_turn_rate']:6.1f}"
        )
    return "\n".join(rows)
