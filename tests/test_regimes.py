"""Preference regimes (tailkit.planning.regimes) on a small tree of the paper's open arena."""

import itertools

import numpy as np
import pytest

from tailkit import TailkitError, paper
from tailkit.motion_models import Primitive
from tailkit.planning.regimes import best_by_label, candidate_labels, composition, regime_map, time_allowance
from tailkit.planning.rrt import PlannerConfig, grow_tree
from tailkit.planning.search import Search
from tailkit.primitives import PrimitiveSet
from tailkit.world import World


@pytest.fixture(scope="module")
def search():
    config = PlannerConfig(n_nodes=3000, n_particles=8, directions=paper.DIRECTIONS, nearest="affinity")
    tree = grow_tree(paper.START, World.paper(), PrimitiveSet.paper(), config, np.random.default_rng(3), progress=False)
    return Search(tree, paper.GOAL, goal_term="final")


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
