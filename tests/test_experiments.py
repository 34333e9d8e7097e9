"""The experiments of Sec. VI-C in the simulation: picklable trials, any executor, same seeds same results,
the summaries of Figs. 9-12 and their JSON record.

The trials are built by hand from one small U2 plan (a 3000-vertex tree), so the file runs in seconds.
"""

import json
import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, replace

import numpy as np
import psutil  # test extra
import pytest

from tailkit import TailkitError, paper
from tailkit.execution import ClosedLoopSettings
from tailkit.motion_models import Primitive
from tailkit.paper import experiments as ex
from tailkit.planning.rrt import PlannerConfig
from tailkit.planning.search import GOAL_REGION
from tailkit.sim.robot import load_sim_models, simulated_primitive_set
from tailkit.world import World

PRIMS = simulated_primitive_set(load_sim_models())
CONFIG = PlannerConfig(n_nodes=3000, n_particles=16, directions=(-1,), allowed=(Primitive.U2,))
ALPHA = (3e-4, 1 - 3e-4, 0.0)
SETTINGS = ClosedLoopSettings(replan_nodes=1500, replan_particles=8)


@pytest.fixture(scope="module")
def plan():
    return ex.make_plan(PRIMS, ALPHA, World.paper(), CONFIG, seed=0, progress=False)


@pytest.fixture(scope="module")
def trials(plan) -> list[ex.Trial]:
    """Two planners x two seeds, and one replanning trial (its new trees come from the trial's seed)."""
    out = [
        ex.Trial("open", "U2-only", planner, seed, plan, PRIMS, World.paper(), CONFIG, SETTINGS)
        for planner in ("simple", "adjustable")
        for seed in (0, 1)
    ]
    return out + [ex.Trial("open", "U2-only", "replanning", 2, plan, PRIMS, World.paper(), CONFIG, SETTINGS)]


def _python_children() -> set[int]:
    """Live child processes of this test process (pool workers are forked Python interpreters)."""
    out = set()
    for p in psutil.Process().children(recursive=True):
        try:
            if p.status() != psutil.STATUS_ZOMBIE:
                out.add(p.pid)
        except (psutil.NoSuchProcess, psutil.AccessDenied):
            continue
    return out


@pytest.fixture(scope="module")
def process_results(trials):
    before = _python_children()
    results = ex.run_trials(trials, max_workers=2, progress=False)
    leftover = _python_children() - before
    return results, leftover


def _timeless(r: ex.TrialResult) -> ex.TrialResult:
    """A result without its wall-clock fields (they are the only ones that may differ between runs)."""
    return replace(r, wall_time=0.0, planning_time=0.0)


def test_the_plan(plan):
    assert set(plan.kinds) == {Primitive.U2}
    np.testing.assert_allclose(plan.states[0], paper.START)
    assert GOAL_REGION.contains(plan.states[-1], paper.GOAL)


def test_process_pool_results_are_complete_and_in_order(trials, process_results):
    results, _ = process_results
    assert len(results) == len(trials)
    for t, r in zip(trials, results, strict=True):
        assert (r.scenario, r.preference, r.planner, r.seed) == (t.scenario, t.preference, t.planner, t.seed)
        # error: distance to the experiment's goal X_G, which execution aims at (replanning too).
        goal = t.goal
        assert r.error == pytest.approx(math.hypot(r.final[0] - goal[0], r.final[1] - goal[1]), rel=1e-12)
        assert r.steps == sum(r.counts.values()) >= 1 and r.counts["U0"] == r.counts["U1"] == 0
        assert r.time > 0 and r.wall_time > 0 and isinstance(r.collided, bool)
        assert all(isinstance(v, float) for v in r.final)
    simple = [r for r in results if r.planner == "simple"]
    assert all(r.steps == len(trials[0].plan) and r.replans == 0 for r in simple)
    assert results[-1].planner == "replanning" and results[-1].planning_time > 0


def test_no_worker_process_is_left(process_results):
    _, leftover = process_results
    assert leftover == set()


def test_any_executor_same_results(trials, process_results):
    results, _ = process_results
    with ThreadPoolExecutor(2) as pool:
        threaded = ex.run_trials(trials, executor=pool, progress=False)
        assert pool.submit(lambda: 7).result() == 7  # a caller's executor is left running
    assert [_timeless(r) for r in threaded] == [_timeless(r) for r in results]
    # And a trial run here, in this process, gives the same again.
    assert _timeless(ex.run_trial(trials[1])) == _timeless(results[1])


def test_seeds_matter(process_results):
    results, _ = process_results
    a, b = results[0], results[1]  # simple, seeds 0 and 1
    assert a.final != b.final


def test_a_failing_trial_is_recorded_not_lost_and_leaves_no_worker(trials):
    bad = replace(trials[0], world=World(width=1.5, height=1.5))  # its start lies outside this world
    before = _python_children()
    good, failed = ex.run_trials([trials[0], bad], max_workers=2, progress=False)
    assert _python_children() - before == set()
    assert good.failure is None and np.isfinite(good.error)  # the other trial's result is kept
    # The simulated robot refuses the object outside the arena before any plan is executed.
    assert "GeometryError" in failed.failure and "outside the arena" in failed.failure
    assert np.isnan(failed.error) and failed.steps == 0
    summary = ex.summarize([trials[0], bad], [good, failed])
    assert [s.failures for s in summary] == [1] and summary[0].n == 1  # n: the trials in the numbers
    assert summary[0].mean_error == pytest.approx(good.error)  # NaN results stay out of the numbers


def test_no_trials_no_results():
    assert ex.run_trials([], progress=False) == []


# --------------------------------------------------------------------------------------------------
# Summaries
# --------------------------------------------------------------------------------------------------


def test_summaries_per_group(trials, process_results):
    results, _ = process_results
    summaries = ex.summarize(trials, results)
    assert [(s.preference, s.planner, s.n) for s in summaries] == [
        ("U2-only", "simple", 2),
        ("U2-only", "adjustable", 2),
        ("U2-only", "replanning", 1),
    ]
    goal = np.array(paper.GOAL[:2])
    for s in summaries:
        group = [r for r in results if r.planner == s.planner]
        final = np.array([r.final[:2] for r in group])
        err = np.array([r.error for r in group])
        assert s.precision >= 0 and s.accuracy >= 0
        assert s.precision == pytest.approx(np.sqrt(np.mean(np.sum((final - final.mean(0)) ** 2, axis=1))))
        assert s.accuracy == pytest.approx(np.hypot(*(final.mean(0) - goal)))
        assert s.min_error <= s.mean_error <= s.max_error
        assert s.mean_error == pytest.approx(err.mean())
        assert 0 <= s.arrivals <= s.n and s.arrivals == int(np.sum(err <= paper.ARRIVAL_RADIUS))
        assert 0 <= s.collisions <= s.n and s.collisions == sum(r.collided for r in group)
        assert s.time_mean == pytest.approx(np.mean([r.time for r in group])) and s.time_std >= 0
        assert s.predicted_time == pytest.approx(trials[0].plan.time)
        assert s.replans == pytest.approx(np.mean([r.replans for r in group]))
    assert summaries[-1].precision == 0.0  # one trial: no spread


def test_accuracy_and_errors_use_the_same_goal(trials, process_results):
    results, _ = process_results
    for s in ex.summarize(trials, results):
        assert s.accuracy <= s.mean_error + 1e-12  # |mean(f) - g| <= mean |f - g| for one goal g
        if s.n == 1:
            assert s.accuracy == pytest.approx(s.mean_error, rel=1e-12)


def test_summary_table_has_a_line_per_group(trials, process_results):
    results, _ = process_results
    summaries = ex.summarize(trials, results)
    lines = ex.summary_table(summaries).splitlines()
    assert len(lines) == 1 + len(summaries)
    assert lines[0].split()[:5] == ["scenario", "shape", "preference", "planner", "n"]
    for s, line in zip(summaries, lines[1:], strict=True):
        fields = line.split()
        assert fields[:5] == [s.scenario, s.shape, s.preference, s.planner, str(s.n)]
        assert float(fields[5]) == pytest.approx(s.precision, abs=5e-4)


def test_results_record_is_json(trials, process_results):
    results, _ = process_results
    summaries = ex.summarize(trials, results)
    record = json.loads(json.dumps(ex.results_to_dict(summaries, results)))
    assert record["units"] == "m, s, rad"
    assert len(record["summaries"]) == len(summaries) and len(record["trials"]) == len(results)
    assert record["trials"][0]["final"] == list(results[0].final)
    assert record["summaries"][1] == json.loads(json.dumps(asdict(summaries[1])))


def test_summarize_needs_a_result_per_trial(trials, process_results):
    results, _ = process_results
    with pytest.raises(TailkitError, match="5 trials but 4 results"):
        ex.summarize(trials, results[:4])


# --------------------------------------------------------------------------------------------------
# Building the trials of Figs. 9-12
# --------------------------------------------------------------------------------------------------


class _FakeSearch:
    """Stands in for a tree's search: its plan is ``plans[mode]`` whatever the alpha."""

    def __init__(self, plan):
        self._plan = plan

    def plan(self, alpha):
        return self._plan


@pytest.fixture
def fake_searches(monkeypatch, plan):
    """make_search replaced by a recorder (fig9_trials grows 250k trees otherwise); ``kinds[allowed]`` picks
    the plan a tree of those primitives gives (default: the small U2 plan)."""
    calls, kinds = [], {}

    def fake(primitive_set, world, config, seed, progress=True, **kw):
        calls.append((config, seed))
        return _FakeSearch(kinds.get(config.allowed, plan))

    monkeypatch.setattr(ex, "make_search", fake)
    return calls, kinds


def test_fig9_plans_come_from_one_tree_of_all_primitives_and_a_simple_tree(fake_searches, plan):
    calls, kinds = fake_searches
    kinds[tuple(Primitive)] = plan  # a U2-only plan: only the U2-only column is of its kind
    out = ex.fig9_trials(PRIMS, n_nodes=1234, trials=2, seed=3, planners=("simple", "replanning"), progress=False)
    assert len(out) == len(paper.FIG9_PREFERENCES) * 2 * 2
    shared = [c for c in calls if c[0].allowed == tuple(Primitive)]
    assert sorted(c[0].mode for c in shared) == ["adjustable", "simple"] and {c[1] for c in shared} == {3}
    assert all(
        c[0].directions == (-1,) and c[0].n_nodes == 1234 and c[0].nearest == PlannerConfig.nearest for c in calls
    )
    # The three columns the shared tree cannot give are planned in trees of their own primitives.
    own = {c[0].allowed for c in calls} - {tuple(Primitive)}
    assert own == {ex.COLUMN_PRIMITIVES[k] for k in ("U0-only", "U1-only", "U1+U2")}
    for label in paper.FIG9_PREFERENCES:
        mine = [t for t in out if t.preference == label]
        assert sorted((t.planner, t.seed) for t in mine) == [
            ("replanning", 3000),
            ("replanning", 3001),
            ("simple", 3000),
            ("simple", 3001),
        ]
        assert all(t.scenario == "open" and t.world == World.paper() for t in mine)
        # Replanning searches by the preference: its trees hold all three primitives in every column.
        assert all(t.replan_config.allowed == tuple(Primitive) and t.replan_config.mode == "adjustable" for t in mine)


def test_fig12_trials_plan_around_the_obstacle():
    out = ex.fig12_trials(PRIMS, n_nodes=3000, trials=1, planners=("adjustable",), progress=False)
    assert [t.preference for t in out] == list(paper.FIG12_PREFERENCES)
    world = World.fig12()
    r = PRIMS.system.r
    for t in out:
        assert t.scenario == "obstacle" and t.world == world and t.planner == "adjustable" and t.seed == 0
        states = t.plan.states[:, :2]
        assert world.discs_free(states, r).all()
        assert world.segments_free(states[:-1], states[1:], clearance=r).all()
        np.testing.assert_allclose(t.plan.alpha, paper.FIG12_PREFERENCES[t.preference])


def test_unknown_planners_raise(fake_searches):
    with pytest.raises(TailkitError, match=r"planners must be a non-empty selection of \('simple'"):
        ex.fig9_trials(PRIMS, planners=("bogus",), progress=False)
    with pytest.raises(TailkitError, match="planners must be a non-empty selection"):
        ex.fig9_trials(PRIMS, planners=(), progress=False)


def test_unknown_planners_raise_before_any_tree_is_grown(fake_searches):
    with pytest.raises(TailkitError, match="planners must be"):
        ex.fig9_trials(PRIMS, planners=("bogus",), progress=False)
    assert fake_searches[0] == []


def test_planners_may_be_any_iterable(fake_searches):
    out = ex.fig9_trials(PRIMS, trials=1, planners=(p for p in ("simple", "adjustable")), progress=False)
    assert len(out) == len(paper.FIG9_PREFERENCES) * 2
