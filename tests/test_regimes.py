"""Preference regimes (tailkit.paper.regimes) on a small tree of the paper's open arena."""

import itertools

import numpy as np
import pytest

from tailkit import TailkitError, paper
from tailkit.motion_models import Primitive, ToleranceRegion
from tailkit.paper.regimes import (
    PAPER_ORDER,
    best_by_label,
    candidate_labels,
    composition,
    goal_plan_census,
    in_paper_order,
    lower_hull,
    paper_kind,
    preference,
    regime_map,
    safety_trade,
    step_rate,
    tie_alpha1,
    time_allowance,
)
from tailkit.planning.rrt import PlannerConfig, grow_tree
from tailkit.planning.search import TOLERANCE, Search
from tailkit.planning.tree import Tree
from tailkit.primitives import PrimitiveSet
from tailkit.world import World


def _search(world: World, n_nodes: int, seed: int) -> Search:
    config = PlannerConfig(n_nodes=n_nodes, n_particles=8, directions=paper.DIRECTIONS)
    tree = grow_tree(paper.START, world, PrimitiveSet.paper(), config, np.random.default_rng(seed), progress=False)
    return Search(tree, paper.GOAL)


@pytest.fixture(scope="module")
def search():
    return _search(World.paper(), 3000, 3)


def test_lower_hull_is_what_some_alpha_picks():
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(5, 50, 300), rng.uniform(0, 4, 300)])
    hull = lower_hull(pts)
    assert np.all(np.diff(pts[hull, 0]) > 0) and np.all(np.diff(pts[hull, 1]) < 0)
    picked = {int(np.argmin(a * pts[:, 0] + (1 - a) * pts[:, 1])) for a in np.logspace(-4, -0.01, 4000)}
    assert picked == set(hull.tolist())  # every hull vertex is some alpha's optimum, and nothing else is
    square = np.array([[10.0, 3.0], [20.0, 2.0], [30.0, 0.5], [20.0, 2.5], [15.0, 2.6]])
    assert lower_hull(square).tolist() == [0, 2]  # (20, 2) lies above the chord from (10, 3) to (30, 0.5)
    with pytest.raises(TailkitError, match=r"\(m, 2\)"):
        lower_hull(np.zeros((3, 3)))


def test_paper_kinds():
    assert paper_kind([0] * 20) == "U0-only" and paper_kind([0] * 30) is None
    assert paper_kind([1] * 12) == "U1-only" and paper_kind([1] * 7) is None
    assert (
        paper_kind([1, 2, 2, 2, 1, 1]) == "mix" and paper_kind([1, 1, 2]) is None and paper_kind([0, 1, 2, 2]) is None
    )
    assert paper_kind([2] * 4) == "U2-only" and paper_kind([2] * 6) is None


def _four_kinds_tree() -> Tree:
    """Four goal plans by hand: 20 U0, 12 U1, 1 U1 + 3 U2 + 2 U1 (Fig. 8's mix) and 4 U2, each step's u taking
    1.5, 2.0 and 1.6 s for U0, U1, U2. The last strike ends 12 cm short of the goal, inside the goal region,
    where a strike lands within it with probability 0.6 (J2's goal term), and half its particles 0.5 m off."""
    chains = {0: [0] * 20, 1: [1] * 12, 2: [1, 2, 2, 2, 1, 1], 3: [2] * 4}
    move = {0: 1.5, 1: 2.0, 2: 1.6}
    states, parents, kinds, times = [paper.START], [-1], [-1], [0.0]
    for row, chain in chains.items():
        prev = 0
        for i, k in enumerate(chain):
            last = i == len(chain) - 1
            short = 0.12 if row == 3 else 0.0
            states.append((paper.GOAL[0] - short, *paper.GOAL[1:]) if last else (-1.5 + 0.1 * i, 1.8 - 0.3 * row, 0.0))
            parents.append(prev), kinds.append(k), times.append(move[k])
            prev = len(states) - 1
    n, P = len(states), 16
    particles = np.repeat(np.asarray(states, np.float32)[:, None, :], P, axis=1)
    particles[-1, ::2, 0] += 0.5  # the fourth strike's particles: half of them 0.5 m off
    prims = PrimitiveSet.paper()
    return Tree(
        states=np.asarray(states, float),
        robots=np.zeros((n, 3)),
        parents=np.asarray(parents, np.int32),
        kinds=np.asarray(kinds, np.int8),
        phis=np.zeros(n),
        directions=np.r_[0, -np.ones(n - 1)].astype(np.int8),
        distances=np.where(np.asarray(kinds) == 0, 0.15, 0.0).astype(np.float32),
        particles=particles,
        weights=np.full((n, P), 1 / P, np.float32),
        edge_time=2.0 * np.asarray(times),
        edge_move_time=np.asarray(times),
        edge_collision=np.zeros(n),
        meta={"transition_covariances": {p.name: prims.model(p).cov.tolist() for p in Primitive}},
    )


def test_regimes_run_in_the_papers_order_on_a_tree_of_the_four_kinds():
    search = Search(_four_kinds_tree(), paper.GOAL)
    regimes = regime_map(search)
    assert tuple(r.label for r in regimes) == PAPER_ORDER and in_paper_order(regimes)
    kinds = [paper_kind(search.plan([a1, 1 - a1, 0.0]).kinds) for a1 in paper.FIG8_ALPHA1]
    assert kinds == ["U0-only", "U1-only", "mix", "U2-only"]
    census = goal_plan_census(search)
    assert census == {"goal plans": 4, "U0-only": 1, "U1-only": 1, "mix": 1, "U2-only": 1, "other": 0}
    # With J1 counting every motion (twice u here) each boundary moves to half the alpha1.
    every_motion = Search(_four_kinds_tree(), paper.GOAL, j1="all")
    assert [paper_kind(every_motion.plan([a1, 1 - a1, 0.0]).kinds) for a1 in (1e-4, 2e-4)] == ["mix", "U2-only"]
    assert not in_paper_order(regime_map(search, np.logspace(-6, -4.5, 20)))


def test_composition_labels():
    assert composition([1, 1, 1]) == "U1"
    assert composition([Primitive.U2, Primitive.U1, Primitive.U2]) == "U1+U2"
    assert composition([]) == ""
    with pytest.raises(TailkitError, match="0, 1 or 2"):
        composition([3])


def test_regimes_tile_the_grid_and_agree_with_the_search(search):
    grid = np.logspace(-6, -2, 41)
    regimes = regime_map(search, grid)
    assert regimes[0].low == grid[0] and regimes[-1].high == grid[-1]
    labels = candidate_labels(search)
    i = 0
    for before, after in itertools.pairwise(regimes):
        assert before.label != after.label  # a regime ends where the composition changes
    for regime in regimes:
        inside = grid[(grid >= regime.low) & (grid <= regime.high)]
        assert inside.size >= 1
        for a1 in inside:
            node = search.best_node([a1, 1 - a1, 0.0])
            assert node in regime.nodes
            assert labels[list(search.candidates).index(node)] == regime.label
            i += 1
    assert i == grid.size
    assert {r.label for r in regimes} <= set(labels)


def test_best_by_label_and_the_time_allowance(search):
    for a1 in paper.FIG8_ALPHA1:
        alpha = [a1, 1 - a1, 0.0]
        best = best_by_label(search, alpha)
        first = next(iter(best.values()))
        assert first["node"] == search.best_node(alpha)  # the overall optimum heads the sorted dict
        costs = search.costs(alpha)
        labels = np.array(candidate_labels(search))
        for label, b in best.items():
            assert b["J"] == pytest.approx(costs[labels == label].min())
            assert b["steps"] >= 1 and b["time_s"] == pytest.approx(b["J1"] / 1e3)
        names = list(best)
        for label, rival in itertools.pairwise(names):
            gap = best[label]["time_s"] - best[rival]["time_s"]
            # The cheaper composition is exactly the one within its time allowance.
            assert gap <= time_allowance(best, label, rival, a1) + 1e-9
            assert time_allowance(best, rival, label, a1) == pytest.approx(-time_allowance(best, label, rival, a1))
    with pytest.raises(TailkitError, match="no goal plan of composition"):
        time_allowance(best, "U0+U1+U2+U3", names[0], 1e-4)
    with pytest.raises(TailkitError, match="increasing grid"):
        regime_map(search, [1e-4, 1e-5])


@pytest.fixture(scope="module")
def obstacle_search():
    return _search(World.fig12(), 4000, 1)


def test_step_rates_are_what_a_search_counts_a_step():
    """A step's J1 is its u in ms and its J2 the search's term for it; on the U1-U2 tie a metre by either costs
    the same J, and a faster primitive is cheaper a metre above it, a more reliable one below."""
    prims = PrimitiveSet.paper()
    rates = {p: step_rate(prims, p) for p in Primitive}
    states = [paper.START, (-0.5, 0.5, 0.0), (0.3, -0.2, 0.0)]
    # A two-edge tree (U1 then U2) whose J2 sums the two steps' terms (the goal term aside: it ends far away).
    tree = Tree(
        states=np.asarray(states, float),
        robots=np.zeros((3, 3)),
        parents=np.array([-1, 0, 1], np.int32),
        kinds=np.array([-1, 1, 2], np.int8),
        phis=np.zeros(3),
        directions=np.array([0, 1, 1], np.int8),
        distances=np.zeros(3, np.float32),
        particles=np.repeat(np.asarray(states, np.float32)[:, None], 4, axis=1),
        weights=np.full((3, 4), 0.25, np.float32),
        edge_time=np.ones(3),
        edge_move_time=np.ones(3),
        edge_collision=np.zeros(3),
        meta={"transition_covariances": {p.name: prims.model(p).cov.tolist() for p in Primitive}},
    )
    assert Search(tree, paper.GOAL, goal_region=ToleranceRegion(0.15)).accuracy[2] == pytest.approx(
        rates[Primitive.U1].j2 + rates[Primitive.U2].j2
    )
    for p, r in rates.items():
        motions = prims.motions(prims.command(p, 0.3, -1), (0.2, 0.1, 1.0), (-1.0, 0.5, 0.0))
        assert r.j1 == pytest.approx(motions.times[1] * 1e3)  # u's time does not depend on the pose
        assert r.travel > 0.2
    drag, strike = rates[Primitive.U1], rates[Primitive.U2]
    assert strike.j1_per_metre < drag.j1_per_metre and strike.j2_per_metre > drag.j2_per_metre
    tie = tie_alpha1(drag, strike)
    assert 1e-4 < tie < 3e-4
    for a1, faster_wins in ((tie, None), (tie * 1.1, True), (tie / 1.1, False)):
        cost = [a1 * r.j1_per_metre + (1 - a1) * r.j2_per_metre for r in (drag, strike)]
        if faster_wins is None:
            assert cost[0] == pytest.approx(cost[1])
        else:
            assert (cost[1] < cost[0]) is faster_wins
    with pytest.raises(TailkitError, match="faster and less reliable"):
        tie_alpha1(strike, drag)
    assert step_rate(prims, "U2", TOLERANCE).j2 == strike.j2


def test_preference_takes_alpha3_from_accuracy_or_from_both():
    assert preference(1e-4, 0.4).tolist() == pytest.approx([1e-4, 1 - 1e-4 - 0.4, 0.4])
    both = preference(1e-4, 0.4, "both")
    assert both.sum() == pytest.approx(1) and both[2] == 0.4
    assert both[0] / both[1] == pytest.approx(1e-4 / (1 - 1e-4))  # the time/accuracy balance is kept
    assert preference(0.3, 0.9).tolist() == pytest.approx([0.25, 0.0, 0.75])  # alpha2 clipped, renormalized
    with pytest.raises(TailkitError, match="take must be one of"):
        preference(1e-4, 0.1, "time")


def test_raising_alpha3_never_raises_the_collision_cost(obstacle_search):
    s = obstacle_search
    for a1 in (1e-5, 1e-4, 3e-4):
        both = [s.plan(preference(a1, a3, "both")).costs for a3 in np.arange(0, 0.96, 0.05)]
        paper_ = [s.plan(preference(a1, a3)).costs for a3 in np.arange(0, 0.96, 0.05)]
        # J = (1 - a3) C + a3 J3 along "both": the optimum's J3 cannot grow with a3; along the paper's
        # parametrization J = base + a3 (J3 - J2): J3 - J2 cannot grow.
        assert all(b["J3"] <= a["J3"] + 1e-12 for a, b in itertools.pairwise(both))
        assert all(b["J3"] - b["J2"] <= a["J3"] - a["J2"] + 1e-12 for a, b in itertools.pairwise(paper_))
        for take in ("accuracy", "both"):
            t = safety_trade(s, a1, take)
            plans = [s.plan(preference(a1, a3, take)) for a3 in np.arange(0, 0.951, 0.05)]
            assert t["collision"] == plans[0].collision_likelihood
            assert t["safest_collision"] == min(p.collision_likelihood for p in plans) <= t["collision"]
            safer_and_slower = [
                p for p in plans if p.collision_likelihood <= t["collision"] - 0.05 and p.time > t["time_s"]
            ]
            assert t["trades"] == bool(safer_and_slower)


def test_preferences_steer_around_an_obstacle():
    """Time-blind plans drag, a safety-heavy preference takes the tree's least colliding goal plan, and a
    time-heavy one strikes: different preferences, different plans (a box off the start-goal line)."""
    from tailkit.world import Rectangle

    s = _search(World.paper().with_obstacles(Rectangle((0.35, 0.25), (0.4, 0.4))), 20_000, 5)
    blind, safe, hurried = (s.plan(a) for a in ((1e-5, 1 - 1e-5, 0.0), (1e-5, 0.1 - 1e-5, 0.9), (3e-3, 1 - 3e-3, 0.0)))
    assert blind.counts["U2"] == 0 and hurried.counts["U2"] > 0
    likelihoods = [s.plan_to(int(c), safe.alpha).collision_likelihood for c in s.candidates]
    assert safe.collision_likelihood <= min(likelihoods) + 0.01 < blind.collision_likelihood
    assert len({tuple(p.nodes) for p in (blind, safe, hurried)}) == 3
