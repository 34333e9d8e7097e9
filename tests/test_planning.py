"""The particle RRT (Alg. 2-3), the search phase (Eqs. 2-4) and the Plan: invariants with numbers."""

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from tailkit import TailkitError, paper
from tailkit.errors import PlanningError
from tailkit.motion_models import Primitive, ToleranceRegion, to_model_frame
from tailkit.planning.rrt import PlannerConfig, grow_tree, object_hit_probability
from tailkit.planning.search import GOAL_REGION, J1_UNIT, TOLERANCE, Search, check_alpha
from tailkit.planning.tree import Tree, accumulate
from tailkit.primitives import PrimitiveSet
from tailkit.world import Rectangle, World

PRIMS = PrimitiveSet.paper()
OPEN = World.paper()
OBSTACLE = World.fig12()
R = PRIMS.system.r


def _grow(n=3000, world=OPEN, seed=1, **kw):
    cfg = PlannerConfig(n_nodes=n, n_particles=kw.pop("n_particles", 24), directions=kw.pop("directions", (-1,)), **kw)
    return grow_tree(paper.START, world, PRIMS, cfg, np.random.default_rng(seed), progress=False)


@pytest.fixture(scope="module")
def simple_tree():
    return _grow(3000, mode="simple")


@pytest.fixture(scope="module")
def obstacle_tree():
    return _grow(6000, world=OBSTACLE, directions=(1, -1))


@pytest.fixture(scope="module")
def fig8_tree():
    # Large enough that every Fig. 8 preference finds its own kind of plan; about 4 s.
    return _grow(40_000, n_particles=32, seed=0)


def test_tree_arrays(simple_tree):
    t = simple_tree
    assert len(t) == 3000 and t.particles.shape == (3000, 24, 3)
    np.testing.assert_allclose(t.states[0], paper.START)
    assert t.parents[0] == -1 and np.all(t.parents[1:] < np.arange(1, len(t))) and np.all(t.parents[1:] >= 0)
    np.testing.assert_allclose(t.weights.sum(axis=1), 1.0, rtol=1e-5)
    # PrimitiveSet equally distributed (Sec. VI-C), up to the rejection of U2's wide strike near walls.
    share = np.bincount(t.kinds[1:], minlength=3) / (len(t) - 1)
    assert np.all(share > 0.2), share
    assert set(np.unique(t.directions[1:])) == {-1}


def test_predicted_states_follow_the_mean(simple_tree):
    t = simple_tree
    for p in Primitive:
        m = np.flatnonzero(t.kinds == p)
        d = t.distances[m].astype(float) if p is Primitive.U0 else None
        mean = PRIMS.displacement_means(p, t.phis[m], t.directions[m], d)
        got = t.states[m] - t.states[t.parents[m]]
        np.testing.assert_allclose(got[:, :2], mean[:, :2], atol=1e-6)
        np.testing.assert_allclose(np.cos(got[:, 2] - mean[:, 2]), 1.0, atol=1e-6)


@pytest.mark.parametrize("p", [Primitive.U1, Primitive.U2])
def test_edge_particles_follow_the_model(simple_tree, p):
    """In simple mode every particle of an edge moves by a draw of the edge's model at the edge's phi."""
    t = simple_tree
    m = np.flatnonzero(t.kinds == p)
    P = t.n_particles
    step = (t.particles[m] - t.particles[t.parents[m]]).astype(float).reshape(-1, 3)
    local = to_model_frame(step, np.repeat(t.phis[m], P), np.repeat(t.directions[m], P))
    model = PRIMS.model(p)
    local[:, 2] = model.mean[2] + np.angle(np.exp(1j * (local[:, 2] - model.mean[2])))
    n = len(local)
    sd = np.sqrt(np.diag(model.cov))
    assert np.all(np.abs(local.mean(axis=0) - model.mean) < 5 * sd / np.sqrt(n) + 1e-5)
    assert np.all(np.abs(np.cov(local.T) - model.cov) < 6 * np.outer(sd, sd) / np.sqrt(n) + 1e-6)


def test_u0_particles_move_by_eq8(simple_tree):
    t = simple_tree
    m = np.flatnonzero(t.kinds == Primitive.U0)
    P = t.n_particles
    step = (t.particles[m] - t.particles[t.parents[m]]).astype(float).reshape(-1, 3)
    local = to_model_frame(step, np.repeat(t.phis[m], P), np.repeat(t.directions[m], P))
    d = np.repeat(t.distances[m], P).astype(float)
    assert np.all((d >= 0.05 - 1e-6) & (d <= PRIMS.system.max_drag_distance + 1e-6))
    # x: the drag distance, with the 0.5 cm noise of the U0 model (float32 storage adds ~1e-7).
    assert abs(np.std(local[:, 0] - d) - 0.005) < 0.0005
    assert abs(np.mean(local[:, 0] - d)) < 0.0005


def test_adjustable_keeps_particles_closer_than_simple(simple_tree):
    adj = _grow(3000, mode="adjustable")
    np.testing.assert_array_equal(adj.parents, simple_tree.parents)  # same seed, same tree
    deep = np.argsort(adj.depths())[-200:]

    def spread(t):
        return np.linalg.norm(t.particles[deep, :, :2] - t.states[deep, None, :2], axis=-1).mean()

    assert spread(adj) < 0.5 * spread(simple_tree)


def test_same_seed_same_tree():
    a, b, c = _grow(800, seed=5), _grow(800, seed=5), _grow(800, seed=6)
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.particles, b.particles)
    assert not np.array_equal(a.states, c.states)


def test_no_robot_path_or_object_crosses_the_obstacle(obstacle_tree):
    t = obstacle_tree
    assert OBSTACLE.discs_free(t.states[:, :2], R).all()
    assert OBSTACLE.segments_free(t.states[t.parents[1:], :2], t.states[1:, :2], clearance=R).all()
    rng = np.random.default_rng(0)
    for j in rng.choice(np.arange(1, len(t)), 60, replace=False):
        i = t.parents[j]
        m = PRIMS.motions(t.command(int(j)), t.states[i], t.robots[i], object_after=t.states[j])
        # Exact check: the continuous path keeps the robot radius, so any fine sampling of it does too.
        assert OBSTACLE.path_free(m.sample(0.005), clearance=PlannerConfig().robot_radius - 1e-9)
        assert m.time == pytest.approx(t.edge_time[j], rel=1e-9)
        np.testing.assert_allclose(m.robot_end, t.robots[j], atol=1e-9)


def test_particles_that_hit_the_obstacle_lose_their_weight():
    world = World.paper().with_obstacles(Rectangle((0.0, 0.0), (0.8, 0.8)))
    t = _grow(3000, world=world, mode="simple")
    # A particle keeps its parent's weight times 1 - Phi(-c / h) (renormalized), c its disc's clearance and h
    # its set's bandwidth: a disc in collision (c < 0) keeps at most half its weight.
    child = np.flatnonzero(t.parents >= 0)
    parent = t.weights[t.parents[child]].astype(float)
    xy = t.particles[child, :, :2].astype(float)
    keep = 1.0 - object_hit_probability(world, xy, parent, R)
    expected = parent * keep / (parent * keep).sum(axis=1, keepdims=True)
    np.testing.assert_allclose(t.weights[child], expected, rtol=1e-5, atol=1e-7)
    c = world.clearance(xy.reshape(-1, 2)).reshape(keep.shape) - R
    assert np.count_nonzero((c < 0) & (parent > 1e-6)) > 10 and np.all(keep[c < 0] <= 0.5)
    assert np.all(t.edge_collision[1:] >= 0) and np.all(t.edge_collision <= 1)


def test_dijkstra_on_the_tree_is_accumulation(simple_tree):
    t = simple_tree
    edge = t.edge_time
    n = len(t)
    graph = csr_matrix((edge[1:] + 1e-12, (t.parents[1:], np.arange(1, n))), shape=(n, n))
    reference = dijkstra(graph, indices=0)
    np.testing.assert_allclose(accumulate(t.parents, edge), reference, rtol=1e-9)


def test_plans_start_at_start_end_in_goal_and_costs_recompute(fig8_tree):
    t = fig8_tree
    search = Search(t, paper.GOAL)
    for a1 in paper.FIG8_ALPHA1:
        plan = search.plan([a1, 1 - a1, 0.0])
        np.testing.assert_allclose(plan.states[0], paper.START)
        assert GOAL_REGION.contains(plan.states[-1], paper.GOAL)
        # Recompute every objective from the plan's own paths and particles.
        motions = plan.robot_motions(PRIMS)
        assert plan.time == pytest.approx(sum(m.time for m in motions), rel=1e-9)
        J1 = sum(m.times[1] for m in motions) * 1000.0  # ms of each primitive's u
        # Per transition: 1 - P(one step of the model lands within the tolerance of its prediction), and at the
        # end 1 - P(the last step, from the previous prediction, lands in the goal region).
        within = {
            p: PRIMS.model(p).probability_within(np.zeros(3), 0.0, PRIMS.model(p).mean, TOLERANCE) for p in Primitive
        }
        J2 = sum(1 - within[k] for k in plan.kinds)
        last, c = PRIMS.model(plan.kinds[-1], plan.commands[-1].d), plan.commands[-1]
        J2 += 1 - last.probability_within(plan.states[-2], c.phi, paper.GOAL, GOAL_REGION, c.direction)
        J3 = 100.0 * float(t.edge_collision[plan.nodes[1:]].sum())  # percent
        assert plan.costs["J1"] == pytest.approx(J1, rel=1e-9)
        assert plan.costs["J2"] == pytest.approx(J2, rel=1e-5)
        assert plan.costs["J3"] == pytest.approx(J3, rel=1e-9)
        assert plan.costs["J"] == pytest.approx(np.dot([J1, J2, J3], plan.alpha), rel=1e-5)
        # It is the cheapest candidate.
        assert plan.costs["J"] == pytest.approx(search.costs(plan.alpha).min(), rel=1e-9)


def test_fig8_ordering(fig8_tree):
    """Fig. 8: as alpha1 grows, plans get faster and less accurate, from U0 only to U2."""
    search = Search(fig8_tree, paper.GOAL, goal_term="final")
    plans = [search.plan([a1, 1 - a1, 0.0]) for a1 in paper.FIG8_ALPHA1]
    times = [p.time for p in plans]
    assert all(a >= b for a, b in zip(times, times[1:], strict=False))
    assert plans[0].counts["U2"] == 0 and plans[0].counts["U0"] >= 15
    assert plans[-1].counts["U2"] >= 3 and len(plans[-1]) <= 6
    share = [p.counts["U2"] / len(p) for p in plans]
    assert all(a <= b for a, b in zip(share, share[1:], strict=False))
    assert plans[0].costs["J2"] <= plans[-1].costs["J2"]
    # The U1-only regime of alpha1 = 0.0001 needs the long pure-U1 paths of a 250,000-vertex tree:
    # test_fig8_regimes_at_the_papers_scale checks it at that scale.


def test_re_search_does_not_touch_the_tree(fig8_tree):
    before = fig8_tree.states.copy()
    search = Search(fig8_tree, paper.GOAL, goal_term="final")
    a, b = search.plan([1e-5, 1 - 1e-5]), search.plan([3e-4, 1 - 3e-4])
    assert len(a) != len(b)
    np.testing.assert_array_equal(fig8_tree.states, before)


def test_safety_preference_avoids_risk(obstacle_tree):
    goal = (1.0, -1.0, np.pi)
    search = Search(obstacle_tree, goal, goal_region=ToleranceRegion(0.2))
    fast = search.plan([3e-4, 1 - 3e-4, 0.0])
    safe = search.plan([3e-4, 0.5 - 3e-4, 0.5])
    # Weight moved from accuracy to safety: the optimum's J3 - J2 cannot grow (weighted-sum optimality).
    assert safe.costs["J3"] - safe.costs["J2"] <= fast.costs["J3"] - fast.costs["J2"] + 1e-9
    assert 0.0 <= safe.collision_likelihood <= 1.0
    assert safe.collision_likelihood == pytest.approx(1 - np.prod(1 - obstacle_tree.edge_collision[safe.nodes[1:]]))


def test_tree_save_load_round_trip(simple_tree, tmp_path):
    path = simple_tree.save(tmp_path / "tree.npz")
    back = Tree.load(path)
    for name in ("states", "robots", "parents", "particles", "weights", "edge_time", "edge_collision"):
        np.testing.assert_array_equal(getattr(back, name), getattr(simple_tree, name))
    assert back.meta == simple_tree.meta
    (tmp_path / "bad.npz").write_bytes(b"not a tree")
    with pytest.raises(TailkitError, match="cannot read tree"):
        Tree.load(tmp_path / "bad.npz")


def test_no_candidate_is_a_clear_error(simple_tree):
    with pytest.raises(PlanningError, match="no vertex of the tree"):
        Search(simple_tree, paper.GOAL, goal_region=ToleranceRegion(1e-4)).plan([1e-4, 1 - 1e-4])


@pytest.mark.parametrize(
    ("alpha", "match"),
    [
        ([0.5, 0.7], "sum to 1"),
        ([-0.1, 1.1, 0.0], r"lie in \[0, 1\]"),
        ([0.1], "alpha must be"),
        ([np.nan, 1], "alpha"),
    ],
)
def test_bad_alpha(alpha, match):
    with pytest.raises(TailkitError, match=match):
        check_alpha(alpha)


def test_bad_planner_inputs():
    with pytest.raises(TailkitError, match="start .* is outside the arena"):
        grow_tree((9.0, 0.0, 0.0), OPEN, PRIMS, PlannerConfig(n_nodes=10), progress=False)
    with pytest.raises(TailkitError, match="start .* obstacle"):
        grow_tree((0.0, 0.0, 0.0), OBSTACLE, PRIMS, PlannerConfig(n_nodes=10), progress=False)
    with pytest.raises(TailkitError, match="mode must be one of"):
        PlannerConfig(mode="clever")
    with pytest.raises(TailkitError, match="unknown primitive"):
        PlannerConfig(allowed=("U0", "U5"))
    with pytest.raises(TailkitError, match="directions must be"):
        PlannerConfig(directions=(2,))
    with pytest.raises(TailkitError, match="n_nodes must be an integer >= 2"):
        PlannerConfig(n_nodes=1)


def test_only_the_chosen_primitives():
    t = _grow(500, allowed=("U1",))
    assert set(np.unique(t.kinds[1:])) == {int(Primitive.U1)}


@pytest.mark.slow
def test_fig8_at_the_papers_scale_reproduces_the_sweep_record():
    """Seed 0's 250,000 x 64 Fig. 8 tree gives the plans data/sweep.jsonl records for it, bit for bit, and its
    primitives hold equal shares of the tree (Sec. VI-C)."""
    from tailkit.datafiles import data_file
    from tailkit.paper.sweep import SweepTask, read_results, run_task

    task = SweepTask("fig8", 0)
    recorded = next(r for r in read_results(data_file("sweep.jsonl")) if r["key"] == task.key)
    record = run_task(task)
    assert record["plans"] == recorded["plans"] and record["regimes"] == recorded["regimes"]
    assert record["goal_plans"] == recorded["goal_plans"]
    assert record["plans"]["1e-05"]["kind"] == "U0-only" and record["plans"]["0.0001"]["kind"] == "U1-only"


def test_primitives_hold_equal_shares_of_the_tree():
    """Sec. VI-C: the proportions of U0, U1 and U2 are equal over the tree, though U2's paths fail more often."""
    counts = np.bincount(_grow(6000, seed=2).kinds[1:], minlength=3)
    assert counts.max() - counts.min() <= 0.02 * counts.mean(), counts
    sampled = np.bincount(_grow(6000, seed=2, proportions="sampled").kinds[1:], minlength=3)
    assert sampled.max() - sampled.min() > 0.02 * sampled.mean(), sampled  # SAMPLE's uniform draw alone does not


def test_a_tree_that_cannot_grow_is_a_clear_error():
    tiny = World(0.8, 0.8)
    with pytest.raises(PlanningError, match="the tree stopped growing"):
        grow_tree((0.0, 0.0, 0.0), tiny, PRIMS, PlannerConfig(n_nodes=50), robot_start=(0.2, 0.0, 0.0), progress=False)
    with pytest.raises(TailkitError, match="u0_min_distance"):
        grow_tree(paper.START, OPEN, PRIMS, PlannerConfig(n_nodes=50, u0_min_distance=0.5), progress=False)


def test_truncated_tree_file(tmp_path):
    (tmp_path / "t.npz").write_bytes(b"PK\x03\x04 truncated")
    with pytest.raises(TailkitError, match="cannot read tree"):
        Tree.load(tmp_path / "t.npz")


# ----- the paper's definitions on hand-built trees -----------------------------------------------------------


def _hand_tree(states, parents, times, collisions=None, particles=None, spread=0.0, seed=0, kinds=None, move=None):
    """A tree with the given predicted states (n, 3), parents, edge times (s) and P = 64 particles a vertex; its
    edges are U1 (or ``kinds``), the time of u is ``move`` (default: all of it), the models' covariances the paper's."""
    states = np.asarray(states, float)
    n, P = len(states), 64
    if particles is None:
        rng = np.random.default_rng(seed)
        particles = states[:, None, :] + spread * rng.standard_normal((n, P, 3)) * [1, 1, 0]
    return Tree(
        states=states,
        robots=np.zeros((n, 3)),
        parents=np.asarray(parents, np.int32),
        kinds=np.r_[-1, np.ones(n - 1) if kinds is None else kinds].astype(np.int8),
        phis=np.zeros(n),
        directions=np.r_[0, -np.ones(n - 1)].astype(np.int8),
        distances=np.r_[0.0, np.where(np.asarray(kinds if kinds is not None else [1] * (n - 1)) == 0, 0.1, 0.0)].astype(
            np.float32
        ),
        particles=np.asarray(particles, np.float32),
        weights=np.full((n, P), 1 / P, np.float32),
        edge_time=np.asarray(times, float),
        edge_move_time=np.asarray(times if move is None else move, float),
        edge_collision=np.zeros(n) if collisions is None else np.asarray(collisions, float),
        meta={"transition_covariances": {p.name: PRIMS.model(p).cov.tolist() for p in Primitive}},
    )


GOAL = (1.0, -1.0, np.pi)


def test_j1_counts_milliseconds_of_each_primitives_u():
    # Two edges of 2.5 s and 1.25 s in all, 1.0 s and 0.5 s of them in u.
    t = _hand_tree([paper.START, (0.0, 0.0, 0.0), GOAL], [-1, 0, 1], [0.0, 2.5, 1.25], move=[0.0, 1.0, 0.5])
    a = [1e-4, 1 - 1e-4, 0.0]
    plan = Search(t, GOAL).plan(a)
    assert J1_UNIT == 1000.0
    assert plan.time == pytest.approx(3.75) and plan.costs["J1"] == pytest.approx(1500.0)
    assert Search(t, GOAL, j1="all").plan(a).costs["J1"] == pytest.approx(3750.0)
    with pytest.raises(TailkitError, match="j1 must be one of"):
        Search(t, GOAL, j1="u-")


def test_j2_reliability_per_transition_or_from_the_particles():
    """Per transition, a step's term is 1 - P(one step of its model lands within the tolerance of the
    prediction): one number a primitive, whatever the particles; from the particles, the share outside."""
    from tailkit.motion_models import gaussian_region_probability

    # Root -> U1 -> U2 -> U0 (at the goal), the particles 10 cm off their predictions at the two middle steps.
    states = [paper.START, (0.0, 0.0, 0.0), (0.5, -0.5, 0.0), GOAL]
    particles = np.repeat(np.asarray(states, float)[:, None, :], 64, axis=1)
    particles[1:3, :, 0] += 0.1
    t = _hand_tree(states, [-1, 0, 1, 2], [0.0, 1.0, 1.0, 1.0], particles=particles, kinds=[1, 2, 0])
    a = [1e-4, 1 - 1e-4, 0.0]
    step = [
        1 - gaussian_region_probability(np.zeros(3), PRIMS.model(p).cov, np.zeros(3), TOLERANCE)[0] for p in (1, 2, 0)
    ]
    assert step[0] < 0.05 < 0.5 < step[1] and step[2] < 1e-6  # U1 reliable, U2 not, U0 almost exactly
    assert Search(t, GOAL).plan(a).costs["J2"] == pytest.approx(sum(step))
    assert Search(t, GOAL, j2="particles").plan(a).costs["J2"] == pytest.approx(2.0)  # two steps all outside
    bare = Tree(**{**{k: getattr(t, k) for k in Tree.array_names()}, "meta": {}})
    with pytest.raises(TailkitError, match="covariances"):
        Search(bare, GOAL)


def test_j2_goal_term_summed_over_waypoints_as_eq3():
    # Root -> a (far from the goal) -> b (at the goal); all particles on their predicted states.
    t = _hand_tree([paper.START, (0.0, 0.0, 0.0), GOAL], [-1, 0, 1], [0.0, 1.0, 1.0])
    every, final = Search(t, GOAL, goal_term="every", j2="particles"), Search(t, GOAL, j2="particles")
    a = [1e-4, 1 - 1e-4, 0.0]
    assert every.plan(a).costs["J2"] == pytest.approx(1.0)  # waypoint a misses the goal, b hits it
    assert final.plan(a).costs["J2"] == pytest.approx(0.0)
    with pytest.raises(TailkitError, match="goal_term"):
        Search(t, GOAL, goal_term="last")


def test_j2_goal_heading_option():
    # Two vertices at the goal's position: one with the goal's heading, one 0.5 rad off and one step quicker.
    off = (GOAL[0], GOAL[1], GOAL[2] - 0.5)
    t = _hand_tree([paper.START, off, GOAL], [-1, 0, 0], [0.0, 1.0, 2.0])
    a = [1e-4, 1 - 1e-4, 0.0]
    assert Search(t, GOAL).plan(a).nodes[-1] == 1  # any heading: the quicker one
    headed = Search(t, GOAL, goal_region=ToleranceRegion(0.15, 0.2))
    assert headed.candidates.tolist() == [2] and headed.plan(a).nodes[-1] == 2
    # The goal term counts only particles within the heading window: half of them are turned 0.5 rad away.
    turned = t.particles.copy()
    turned[2, ::2, 2] -= 0.5
    t2 = _hand_tree(t.states, t.parents, t.edge_time, particles=turned)
    region = ToleranceRegion(0.15, 0.2)
    particles = Search(t2, GOAL, goal_region=region, j2="particles")
    assert particles.plan(a).costs["J2"] == pytest.approx(particles.accuracy[2] + 0.5, abs=1e-6)
    assert particles.accuracy[2] == pytest.approx(1 - TOLERANCE.fraction(turned[2], GOAL), abs=1e-6)
    # Per transition the goal term is the one-step model's heading spread, whatever the particles.
    step = Search(t2, GOAL, goal_region=region)
    model = PRIMS.model(1)
    inside = model.probability_within(np.asarray(GOAL) - model.displacement_mean(0.0, -1), 0.0, GOAL, region, -1)
    assert step.plan(a).costs["J2"] == pytest.approx(step.accuracy[2] + 1 - inside, abs=1e-6)
    assert 0.0 < 1 - inside < 0.5


def test_j2_goal_term_per_transition_favours_a_precise_last_step():
    """Read per transition, the goal term is the last step's own chance of landing in the goal region: a
    drag that ends on the goal pays less than a strike that ends there, though both clouds sit on it."""
    # Root -> U1 at the goal, root -> U2 at the goal (the U2 edge a little quicker), all particles on the goal.
    t = _hand_tree([paper.START, GOAL, GOAL], [-1, 0, 0], [0.0, 1.0, 1.0], kinds=[1, 2])
    step, particles = Search(t, GOAL), Search(t, GOAL, j2="particles")
    drag, strike = step.goal_miss[1:]
    assert drag < 0.01 < 0.1 < strike < 0.9
    for k, miss in ((1, drag), (2, strike)):
        model = PRIMS.model(k)
        start = np.asarray(GOAL) - model.displacement_mean(0.0, -1)
        assert miss == pytest.approx(1 - model.probability_within(start, 0.0, GOAL, GOAL_REGION, -1), abs=1e-9)
    np.testing.assert_allclose(particles.goal_miss[1:], 0.0)


def test_j3_resolves_likelihoods_below_one_particle():
    """At P = 64 a 0/1 count moves in steps of 1/64; the kernels tell 2 % from 0 % and stay monotone."""

    world = World.paper().with_obstacles(Rectangle((0.0, 0.0), (0.2, 2.0)))
    rng = np.random.default_rng(3)
    cloud = rng.standard_normal((64, 2)) * 0.03  # a 3 cm cloud
    w = np.full(64, 1 / 64)
    face = 0.1 + R  # object centre touching the rectangle's left face at x = -0.1 - R
    likelihood, counts = [], []
    for gap in (0.2, 0.09, 0.07, 0.05, 0.03):
        xy = cloud + [-face - gap, 0.0]
        counts.append(float(w @ ~world.discs_free(xy, R)))
        likelihood.append(float(w @ object_hit_probability(world, xy[None], w[None], R)[0]))
    assert likelihood[0] < 1e-4  # far: nothing
    assert all(a < b for a, b in zip(likelihood, likelihood[1:], strict=False))
    # 7 cm off the face no particle's disc touches it, so a 0/1 count says 0 %; the kernels say about 2 %.
    assert counts[2] == 0.0 and 0.01 < likelihood[2] < 0.03


def test_high_alpha3_takes_the_wide_detour_between_two_obstacles():
    """Two obstacles; a fast path squeezing past them at 2 % collision, a slow detour at ~0 %."""
    risky = [0.0, 2.0, 3.0]
    safe = [0.0, 6.0, 9.0]
    t = _hand_tree(
        [paper.START, (0.0, 0.0, 0.0), GOAL, (-1.5, -1.5, 0.0), GOAL],
        [-1, 0, 1, 0, 3],
        [0.0, risky[1], risky[2], safe[1], safe[2]],
        collisions=[0.0, 0.02, 0.0, 1e-6, 1e-6],
    )
    search = Search(t, GOAL)
    assert search.plan([3e-4, 0.6, 0.4 - 3e-4]).nodes[-1] == 2  # speed wins
    plan = search.plan([0.0, 0.01, 0.99])  # time weighs nothing: 0.99 * 2 % against 0.01 * 0
    assert plan.nodes[-1] == 4 and plan.collision_likelihood < 1e-5


def test_plain_nearest_is_algorithm_2():
    """Every candidate extends the vertex whose predicted successor lies nearest its sample (whole tree)."""
    from tailkit.planning import rrt

    t = _grow(400, seed=5)
    cfg = PlannerConfig(n_nodes=400, n_particles=24, directions=(-1,), nearest="plain")
    index = {"all": rrt._NearestIndex(len(t), OPEN.bounds)}
    index["all"].add(np.arange(len(t)), rrt._embed(t.states, cfg.theta_weight))
    b = rrt._extend(t.states, t.robots, index, OPEN, PRIMS, cfg, np.random.default_rng(9), 300)
    delta = b.new - b.parent
    query = rrt._embed(b.target - delta, cfg.theta_weight)
    dist = np.linalg.norm(query[:, None, :] - rrt._embed(t.states, cfg.theta_weight)[None], axis=-1)
    np.testing.assert_array_equal(b.near, np.argmin(dist, axis=1))
    with pytest.raises(TailkitError, match="nearest"):
        PlannerConfig(nearest="closest")


def test_same_tree_whatever_the_thread_count(monkeypatch):
    """The batch split (chunks), not the threads, fixes the result: one worker thread gives the same bytes."""
    from tailkit.planning import rrt

    a = _grow(3000, seed=4)
    monkeypatch.setattr(rrt.os, "cpu_count", lambda: 1)
    b = _grow(3000, seed=4)
    for name in Tree.array_names():
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name


def test_compiled_region_fraction_matches_tolerance_region(obstacle_tree):
    from tailkit.planning.search import region_fraction

    t = obstacle_tree
    for region in (TOLERANCE, GOAL_REGION, ToleranceRegion(0.3, 0.4)):
        np.testing.assert_allclose(
            region_fraction(t, region, t.states), region.fraction(t.particles, t.states, t.weights), atol=1e-6
        )
        np.testing.assert_allclose(
            region_fraction(t, region, paper.GOAL), region.fraction(t.particles, paper.GOAL, t.weights), atol=1e-6
        )


def test_non_dominated_front():
    from tailkit.planning.search import non_dominated

    pts = np.array([[1.0, 5.0], [2.0, 3.0], [3.0, 4.0], [4.0, 1.0], [2.0, 3.0], [5.0, 1.0]])
    assert non_dominated(pts).tolist() == [True, True, False, True, True, False]
    with pytest.raises(TailkitError, match="points"):
        non_dominated([1.0, 2.0])


def test_compiled_path_samples_match_path_batch():
    """The growth's compiled path sampling gives PathBatch.sample's positions and World.clearance's values."""
    from tailkit.planning import kernels

    rng = np.random.default_rng(2)
    n = 200
    obj = np.column_stack([rng.uniform(-1.5, 1.5, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    for p in Primitive:
        d = np.full(n, 0.1) if p is Primitive.U0 else None
        batch, _ = PRIMS.path_batch(p, obj, obj - [0.5, 0.0, 0.0], rng.uniform(0, 2 * np.pi, n), -1.0, d)
        xy, c = np.empty((n, 40, 2)), np.empty((n, 40))
        hw, hh = 0.5 * OPEN.width, 0.5 * OPEN.height
        segments = (batch.segment_poses, batch.cumulative_lengths, batch.turns, batch.lengths, batch.radii, hw, hh)
        spacing = batch.total_lengths / 39
        low, at = kernels.path_clearances(*segments, spacing, -np.inf, xy, c)
        ref = batch.sample(40)[..., :2]
        np.testing.assert_allclose(xy, ref, atol=1e-12)
        np.testing.assert_allclose(c, OPEN.clearance(ref.reshape(-1, 2)).reshape(n, 40), atol=1e-12)
        want_low, want_at = kernels.tightest(c, spacing)
        np.testing.assert_array_equal(low, want_low)
        np.testing.assert_array_equal(at, want_at)
        # With a floor a path may stop early, but exactly the paths whose bound is below it end below it.
        floor = float(np.median(want_low))
        low, _ = kernels.path_clearances(*segments, spacing, floor, xy, c)
        np.testing.assert_array_equal(low < floor, want_low < floor)
        np.testing.assert_array_equal(low[want_low >= floor], want_low[want_low >= floor])


def test_grid_nearest_is_exact_inside_and_outside_the_arena():
    from tailkit.planning import rrt

    rng = np.random.default_rng(8)
    states = np.column_stack([OPEN.sample_free(5000, rng, R), rng.uniform(-np.pi, np.pi, 5000)])
    points = rrt._embed(states, 0.1)
    index = rrt._NearestIndex(len(points), OPEN.bounds)
    # Laid out anew three times, then the last 1,000 points linked into per-cell lists (5,000 <= 1.25 * 4,000).
    for lo, hi in ((0, 1), (1, 40), (40, 4000), (4000, 5000)):
        index.add(np.arange(lo, hi) + 7, points[lo:hi])
    assert (index.laid_out, len(index)) == (4000, 5000)
    # Queries over twice the arena: NEAREST queries X_rand - mean, which can lie beyond the walls.
    q = rrt._embed(
        np.column_stack([rng.uniform(-5, 5, (3000, 1)), rng.uniform(-4, 4, (3000, 1)), rng.uniform(-4, 4, 3000)]), 0.1
    )
    np.testing.assert_array_equal(index.query(q), cKDTree(points).query(q)[1] + 7)


def test_accumulate_needs_parents_before_children():
    np.testing.assert_array_equal(accumulate(np.array([-1, 0, 1, 0]), np.array([1.0, 2.0, 3.0, 4.0])), [1, 3, 6, 5])
    with pytest.raises(TailkitError, match="parent index below"):
        accumulate(np.array([-1, 2, 0]), np.ones(3))
