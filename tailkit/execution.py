"""Closed-loop execution of plans on a robot: the three planners of Kim & Shell, Sec. VI-B.

* ``simple``: the plan's own phis, open loop (the robot still drives its u- to where it sees the object);
* ``adjustable``: before each primitive, phi is re-aimed from the observed object pose at the plan's next
  predicted state (`tailkit.motion_models.aim`, as the adjustable tree re-aims its particles);
* ``replanning`` ("adjustable + replanning"): adjustable, and after each motion a new tree is grown from the
  observed state and a new plan searched with the same preferences, as the paper does
  (``replan_rule="every_motion"``, the default). ``replan_rule="threshold"`` replans only when the observed
  object lies more than ``replan_distance`` from the state the plan predicted (or the plan is used up
  outside the goal region), which costs fewer trees.

The plan a planner executes is the caller's: the paper's *simple* planner executes a plan searched in a
simple-mode tree (`tailkit.planning.rrt.PlannerConfig.mode`), the other two a plan of an adjustable tree
(`tailkit.paper.experiments` does so).

The robot is anything with the `tailkit.robot.Robot` interface, and nothing it reports is trusted: every
observation must hold finite poses inside the arena and every duration must be a finite number of
seconds >= 0. On a bad report, or any error while executing, the robot is stopped at once and
`ExecutionInterrupted` carries what was executed up to then (the fault is its ``__cause__``; a ``stop()``
that fails too is kept as its ``stop_error``). Units: m, s, rad.

Nothing the robot does can hang a run: every ``observe()``, ``execute()`` and ``stop()`` runs in a worker
thread that is waited for at most ``observe_timeout``, ``execute_timeout`` or ``stop_timeout``
(`ClosedLoopSettings`). A call past its limit is a `RobotTimeout`: the robot is told to stop (that call
bounded too) and `ExecutionInterrupted` is raised with the partial result. Python cannot kill a thread, so
a call that never returns stays blocked in its (daemon) thread; what a real driver must do about that is
in `tailkit.robot`.
"""

from __future__ import annotations

import math
import numbers
import threading
import time as _time
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import partial
from typing import NoReturn, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from tailkit.command import Command
from tailkit.errors import PlanningError, TailkitError
from tailkit.motion_models import Primitive, ToleranceRegion, aim
from tailkit.paths import RobotPath
from tailkit.planning.rrt import PlannerConfig, check_pose_free, check_robot_clear, grow_tree
from tailkit.planning.search import GOAL_REGION, GOAL_TERMS, Plan, Search
from tailkit.primitives import PrimitiveSet
from tailkit.robot import BACK_UP, TRACKER_ERROR, Observation, Robot
from tailkit.validation import FloatArray, integer_at_least, pose
from tailkit.world import World

PLANNERS = ("simple", "adjustable", "replanning")
REPLAN_RULES = ("every_motion", "threshold")


@dataclass(frozen=True)
class ClosedLoopSettings:
    """Settings of closed-loop execution.

    Attributes:
        replan_rule: when the replanning planner replans: "every_motion" (Sec. VI-B) or "threshold".
        replan_distance: with the threshold rule, replan when the observed object is this far from the
            predicted state (m).
        max_replans: most replanning attempts a run.
        replan_nodes, replan_particles: size of a replanning tree (vertices, particles a vertex).
        start_tolerance: largest distance (m) between the plan's start and the observed object.
        max_steps: most primitives a run executes (a guard against endless replanning).
        goal_term: the J2 goal term of replanning searches (`tailkit.planning.search.Search`).
        observe_timeout: longest wait for one ``observe()`` (s); a tracker answers in milliseconds, so a
            reading 5 s late means it has dropped out.
        execute_timeout: longest wait for one ``execute()`` (s); the paper's primitives take 3-16 s (the
            planner's edge times), a simulated one under 1 s of computing, so 300 s is a stalled robot, not a
            slow primitive, even on a busy machine.
        stop_timeout: longest wait for ``stop()`` (s).
    """

    replan_rule: str = "every_motion"
    replan_distance: float = 0.15
    max_replans: int = 30
    replan_nodes: int = 20_000
    replan_particles: int = 32
    start_tolerance: float = 0.10 + 2 * TRACKER_ERROR
    max_steps: int = 60
    goal_term: str = GOAL_TERMS[0]
    observe_timeout: float = 5.0
    execute_timeout: float = 300.0
    stop_timeout: float = 5.0

    def __post_init__(self) -> None:
        if self.replan_rule not in REPLAN_RULES:
            raise TailkitError(f"replan_rule must be one of {REPLAN_RULES}, got {self.replan_rule!r}")
        if self.goal_term not in GOAL_TERMS:
            raise TailkitError(f"goal_term must be one of {GOAL_TERMS}, got {self.goal_term!r}")
        for name in ("replan_distance", "start_tolerance"):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0:
                raise TailkitError(f"{name} must be > 0 m, got {v!r}")
        for name, low in (("max_replans", 0), ("replan_nodes", 2), ("replan_particles", 1), ("max_steps", 1)):
            integer_at_least(getattr(self, name), name, low)
        for name in ("observe_timeout", "execute_timeout", "stop_timeout"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not (math.isfinite(v) and float(v) > 0):
                raise TailkitError(f"{name} must be a finite number of seconds > 0, got {v!r}")


@dataclass(frozen=True, eq=False)
class Step:
    """One executed primitive: what was commanded, the object pose it was planned from (observed) and the one
    the plan predicted (3,), and how long it took (s)."""

    command: Command
    observed: FloatArray
    predicted: FloatArray
    duration: float


@dataclass(frozen=True, eq=False)
class ExecutionResult:
    """A whole run of a plan.

    Attributes:
        planner: one of PLANNERS.
        goal: goal pose (3,).
        steps: the executed primitives in order.
        final_observed: the object's observed pose at the end (3,).
        replans: how many new plans were made (a replanning attempt whose tree cannot reach the goal makes
            none, but counts towards ``max_replans``); planning_time: wall-clock seconds spent replanning.
        plans: the plan executed first and every replacement.
    """

    planner: str
    goal: FloatArray
    steps: tuple[Step, ...]
    final_observed: FloatArray
    replans: int
    planning_time: float
    plans: tuple[Plan, ...]

    @property
    def time(self) -> float:
        """Execution time of all primitives (s), as the paper reports it (planning not included)."""
        return float(sum(s.duration for s in self.steps))

    @property
    def counts(self) -> dict[str, int]:
        """Executed primitives by name."""
        return {p.name: sum(s.command.primitive is p for s in self.steps) for p in Primitive}


class ExecutionInterrupted(TailkitError):
    """Execution failed part-way; ``result`` holds what was executed up to then (the cause is chained).

    ``stop_error`` is the exception the robot's ``stop()`` raised while handling the fault, or None.
    """

    def __init__(self, message: str, result: ExecutionResult, stop_error: BaseException | None = None) -> None:
        super().__init__(message)
        self.result = result
        self.stop_error = stop_error


class RobotReportError(TailkitError):
    """The robot reported something impossible: a pose that is not finite or outside the arena, a bad duration."""


class RobotTimeout(RobotReportError):
    """A call to the robot did not return within its limit (`ClosedLoopSettings`)."""


_T = TypeVar("_T")


def _bounded(call: Callable[[], _T], timeout: float, what: str) -> _T:
    """``call()`` in a worker thread, waited for at most ``timeout`` s; RobotTimeout if it has not returned.

    The thread is a daemon: a call that never returns cannot be killed, but it keeps neither this run nor
    the interpreter's exit waiting.
    """
    out: list = []

    def work() -> None:
        try:
            out.append((True, call()))
        except BaseException as exc:  # handed to the caller's thread below
            out.append((False, exc))

    worker = threading.Thread(target=work, name=f"tailkit robot {what}", daemon=True)
    worker.start()
    worker.join(timeout)
    if not out:
        raise RobotTimeout(f"the robot's {what} did not return within {timeout:g} s")
    ok, value = out[0]
    if not ok:
        raise value
    return value


def _observe(robot: Robot, world: World, timeout: float) -> Observation:
    """The robot's observation, checked: object and robot poses (3,), finite, inside the arena."""
    obs = _bounded(robot.observe, timeout, "observe()")
    xmin, ymin, xmax, ymax = world.bounds
    poses = []
    for name in ("object", "robot"):
        reported = getattr(obs, f"{name}_pose", None)
        q = pose(reported, f"the robot's observed {name} pose", error=RobotReportError)  # type: ignore[arg-type]
        if not (xmin <= q[0] <= xmax and ymin <= q[1] <= ymax):
            raise RobotReportError(
                f"the robot observed the {name} at {q[:2].round(3).tolist()} m, outside the arena x in "
                f"[{xmin}, {xmax}], y in [{ymin}, {ymax}]"
            )
        poses.append(q)
    return Observation(poses[0], poses[1], getattr(obs, "time", math.nan))


def _duration(value: object, primitive: Primitive, step: int) -> float:
    """A primitive's reported execution time, checked: a finite real number of seconds >= 0."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) or value < 0:
        raise RobotReportError(
            f"the robot reported duration {value!r} for step {step + 1} ({primitive.name}); a duration is a finite "
            "number of seconds >= 0"
        )
    return float(value)


def _interrupt(robot: Robot, fault: BaseException, result: ExecutionResult, timeout: float) -> NoReturn:
    """Stop the robot (waiting at most ``timeout`` s) and raise ExecutionInterrupted from ``fault``
    (KeyboardInterrupt and the like pass on)."""
    stop_error = None
    try:
        _bounded(robot.stop, timeout, "stop()")
    except Exception as exc:  # the original fault matters more; keep this one beside it
        stop_error = exc
    if not isinstance(fault, Exception):
        if stop_error is not None and hasattr(fault, "add_note"):
            fault.add_note(f"stopping the robot failed too: {type(stop_error).__name__}: {stop_error}")
        raise fault
    message = f"execution stopped after {len(result.steps)} primitive(s): {type(fault).__name__}: {fault}"
    if stop_error is not None:
        message += f"; stopping the robot failed too: {type(stop_error).__name__}: {stop_error}"
    raise ExecutionInterrupted(message, result, stop_error) from fault


def _check_plan(plan: Plan, world: World, primitive_set: PrimitiveSet) -> None:
    if not isinstance(plan, Plan):
        raise TailkitError(f"plan must be a tailkit.planning.search.Plan, got {type(plan).__name__}")
    r = primitive_set.system.r
    bad = np.flatnonzero(~world.discs_free(plan.states[:, :2], r))
    if bad.size:
        k = int(bad[0])
        xmin, ymin, xmax, ymax = world.bounds
        raise PlanningError(
            f"the plan does not fit this world: its state {k} at {plan.states[k, :2].round(3).tolist()} m puts "
            f"the object outside the arena x in [{xmin}, {xmax}], y in [{ymin}, {ymax}] or in an obstacle"
        )
    # The tree only makes moves whose straight object transition is free; a plan from another world may not.
    crossing = np.flatnonzero(~world.segments_free(plan.states[:-1, :2], plan.states[1:, :2], clearance=r))
    if crossing.size:
        k = int(crossing[0])
        raise PlanningError(
            f"the plan does not fit this world: its move {k + 1} from {plan.states[k, :2].round(3).tolist()} to "
            f"{plan.states[k + 1, :2].round(3).tolist()} m takes the object through an obstacle or a wall"
        )


def execute_plan(
    robot: Robot,
    plan: Plan,
    primitive_set: PrimitiveSet,
    planner: str = "adjustable",
    world: World | None = None,
    rng: np.random.Generator | None = None,
    settings: ClosedLoopSettings | None = None,
    goal_region: ToleranceRegion = GOAL_REGION,
    replan_config: PlannerConfig | None = None,
    goal: ArrayLike | None = None,
) -> ExecutionResult:
    """Execute ``plan`` on ``robot`` in closed loop with one of the three planners.

    Args:
        robot: a `tailkit.robot.Robot` (simulated or real).
        plan: the plan to execute; its states must lie in ``world``.
        primitive_set: the models and robot geometry the plan was made with (replanning grows trees with it).
        planner: "simple", "adjustable" or "replanning".
        world: the arena and obstacles (default: the paper's open arena).
        rng: generator of replanning trees (required for "replanning").
        settings: replanning thresholds and sizes.
        goal_region: the region round the goal a plan must end in (replanning searches for it).
        replan_config: primitives and directions of replanning trees (their size comes from ``settings``);
            default all three primitives in the plan's directions.
        goal: the goal pose (3,) that replanning aims at and errors are measured from; default the plan's
            last predicted state.
    """
    if planner not in PLANNERS:
        raise TailkitError(f"planner must be one of {PLANNERS}, got {planner!r}")
    world = world or World.paper()
    settings = settings or ClosedLoopSettings()
    _check_plan(plan, world, primitive_set)
    if planner == "replanning" and not isinstance(rng, np.random.Generator):
        raise TailkitError("the replanning planner needs rng, a numpy.random.Generator for its new trees")
    goal = plan.states[-1].copy() if goal is None else np.asarray(goal, dtype=float).reshape(3).copy()
    if not np.all(np.isfinite(goal)):
        raise TailkitError(f"goal must be a finite pose (x, y, theta), got {goal!r}")
    plans, attempts, planning_time = [plan], 0, 0.0
    steps: list[Step] = []
    obs: Observation | None = None  # the latest valid observation
    i = 0

    def result() -> ExecutionResult:
        final = np.full(3, np.nan) if obs is None else obs.object_pose
        return ExecutionResult(planner, goal, tuple(steps), final, len(plans) - 1, planning_time, tuple(plans))

    try:
        obs = _observe(robot, world, settings.observe_timeout)
    except Exception as exc:
        _interrupt(robot, exc, result(), settings.stop_timeout)
    gap = float(np.hypot(*(obs.object_pose[:2] - plan.states[0, :2])))
    if gap > settings.start_tolerance:
        raise PlanningError(
            f"the plan starts at {plan.states[0, :2].round(3).tolist()} m but the object is observed at "
            f"{obs.object_pose[:2].round(3).tolist()} m ({gap:.3f} m away; at most {settings.start_tolerance} m)"
        )

    try:
        while len(steps) < settings.max_steps:
            off_plan = (
                i < len(plan) and np.hypot(*(obs.object_pose[:2] - plan.states[i, :2])) > settings.replan_distance
            )
            used_up = i >= len(plan)
            arrived = used_up and goal_region.contains(obs.object_pose[None], goal)[0]
            unfinished = used_up and not arrived
            # The robot has finished a motion; when it was the plan's last and landed in the goal region, a
            # new tree could only give the empty plan.
            moved = settings.replan_rule == "every_motion" and i > 0 and not arrived
            if planner == "replanning" and (moved or off_plan or unfinished) and attempts < settings.max_replans:
                t0 = _time.perf_counter()
                new = _replan(obs, goal, plan, world, primitive_set, rng, settings, goal_region, replan_config)  # type: ignore[arg-type]
                planning_time += _time.perf_counter() - t0
                attempts += 1
                if new is not None:
                    plan, i = new, 0
                    plans.append(new)
                    continue
            if i >= len(plan):
                break
            command = plan.commands[i]
            if planner != "simple":
                local = primitive_set.model(command.primitive, command.d).mean
                phi = float(aim(local, command.direction, obs.object_pose[:2], plan.states[i + 1, :2]))
                command = replace(command, phi=phi)
            executed = _bounded(partial(robot.execute, command), settings.execute_timeout, f"execute({command})")
            duration = _duration(executed, command.primitive, len(steps))
            steps.append(Step(command, obs.object_pose, plan.states[i].copy(), duration))
            i += 1
            obs = _observe(robot, world, settings.observe_timeout)
    except BaseException as exc:
        _interrupt(robot, exc, result(), settings.stop_timeout)
    return result()


def _replan(
    obs: Observation,
    goal: FloatArray,
    plan: Plan,
    world: World,
    primitive_set: PrimitiveSet,
    rng: np.random.Generator,
    settings: ClosedLoopSettings,
    goal_region: ToleranceRegion,
    base: PlannerConfig | None,
) -> Plan | None:
    """A new plan from the observed state, or None when no tree from it reaches the goal.

    An object struck against a wall lies closer to it than a tree may start from; it is planned from as far
    inside as that needs, up to the tracker's error (`inside_walls`). A robot that has no room to turn
    where it stands (at a wall, facing it) backs straight up before its next approach, as the robot
    interface says (`tailkit.robot.BACK_UP`), so the tree is grown from the first backed-up pose that
    gives one.
    """
    base = base or PlannerConfig(directions=tuple(sorted({int(x) for x in plan.directions})) or (1, -1))
    config = replace(base, n_nodes=settings.replan_nodes, n_particles=settings.replan_particles)
    obj = inside_walls(world, obs.object_pose, primitive_set.system.r, TRACKER_ERROR)
    try:  # an object in a wall or an obstacle (beyond the tracker's error): no tree starts there
        check_pose_free(world, obj, primitive_set.system.r, "observed object")
    except TailkitError:
        return None
    for back in (0.0, *BACK_UP):
        robot_pose = RobotPath.straight(obs.robot_pose, -back).end if back else obs.robot_pose
        try:  # a robot in a wall, on the object, or with no room to turn: no tree grows from there
            check_pose_free(world, robot_pose, config.robot_radius, "observed robot")
            check_robot_clear(obj, robot_pose, config.robot_radius)
            tree = grow_tree(obj, world, primitive_set, config, rng, robot_start=robot_pose, progress=False)
        except TailkitError:  # PlanningError too: the tree could not grow from there
            continue
        try:
            return Search(tree, goal, goal_region, goal_term=settings.goal_term).plan(plan.alpha)
        except PlanningError:  # the tree grew but reaches no goal: no new plan
            return None
    return None


def inside_walls(world: World, pose: ArrayLike, radius: float, most: float) -> FloatArray:
    """``pose`` (3,) moved inside the arena's walls until a disc of ``radius`` (m) lies clear of them, if that
    takes at most ``most`` m; else the pose as it is. Obstacles are not considered."""
    q = np.array(pose, dtype=float)
    xmin, ymin, xmax, ymax = world.bounds
    margin = radius + 1e-3  # 1 mm more: a disc exactly touching the wall counts as in it
    inside = q.copy()
    inside[0] = min(max(q[0], xmin + margin), xmax - margin)
    inside[1] = min(max(q[1], ymin + margin), ymax - margin)
    return inside if float(np.hypot(*(inside[:2] - q[:2]))) <= most else q


def final_error(result: ExecutionResult, true_final: ArrayLike | None = None) -> float:
    """Distance (m) from the goal of the true final pose (a simulation knows it) or else the observed one."""
    final = result.final_observed if true_final is None else np.asarray(true_final, dtype=float)
    return float(np.hypot(*(final[:2] - result.goal[:2])))
