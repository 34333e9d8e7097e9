"""The search phase (Kim & Shell, Alg. 1 line 4; Eqs. 2-4): the cheapest plan in a tree for preferences alpha.

Objectives, accumulated over the waypoints X_0 ... X_N of a plan (Eq. 3; Sec. VI-B), read as the paper's
text allows (docs: decisions, with each reading's measured effect):

* J1, execution time: the model's estimate of the robot's navigation time, in milliseconds (``J1_UNIT``):
  by default the time of each primitive's own motion u (``j1="move"``). The paper's models "consistently
  underestimate execution cost", a gap traced "to costs in the initialization steps" and, for U0, "the
  reversing motions": the estimate leaves out u- and u+, which the robot drives. ``j1="all"`` counts
  u-, u and u+.
* J2, accuracy: "the reliability of object transitions between nodes, and how close the states are to the
  goal". By default (``j2="transition"``) a transition's term is 1 - the probability that one step of its
  model from the parent's predicted state lands within ``tolerance`` of the prediction (one number a
  primitive); ``j2="particles"`` reads the vertex's particle set instead, whose spread accumulates along
  the path. The goal term reads the same Pr(X_oi) (the paper computes both terms from it): per transition,
  1 - the probability that one step of the edge's model from the parent's predicted state lands within the
  goal region; from the particles, 1 - their share within it. It counts at the final waypoint
  (``goal_term="final"``) or, Eq. 3 read literally, at every waypoint after the start (``"every"``: it
  adds about 1 a waypoint outside the goal, and every alpha then prefers a few strikes). The goal region
  may bound the heading too (``ToleranceRegion(radius, angle)``).
* J3, safety: for every edge the likelihood that the object's particles or the robot's path hit an
  obstacle (`tailkit.planning.rrt`, kernel-resolved), in percent (``J3_UNIT``), the unit in which the paper
  reports collision risk (Fig. 12: "at 40 %").

J(X, alpha) = alpha1 J1 + alpha2 J2 + alpha3 J3 with alpha3 = 1 - alpha1 - alpha2. On a tree every vertex
has one incoming edge, so Dijkstra's algorithm from the root settles each vertex at its parent's cost
plus its edge's: `tailkit.planning.tree.accumulate` computes exactly that. The per-objective sums do not
depend on alpha; a `Search` computes them once, and each new alpha is a weighted sum and an argmin over
the vertices whose predicted state lies in the goal region.

Tolerances (the paper leaves them open): ``TOLERANCE`` and ``GOAL_REGION`` below, with their measured
effect in the comments.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from tailkit.command import Command
from tailkit.errors import PlanningError, TailkitError
from tailkit.motion_models import Primitive, ToleranceRegion, covariance_to_world, gaussian_region_probability
from tailkit.planning.tree import Tree, accumulate
from tailkit.primitives import PrimitiveMotions, PrimitiveSet
from tailkit.validation import FloatArray

#: J1 counts milliseconds of robot navigation time: seconds times this.
J1_UNIT = 1e3
#: J3 counts collision likelihood in percent: the likelihood times this. Measured on three worlds of tailkit's
#: own making (3 seeds each, 250,000 x 64; docs: decisions): at alpha3 = 0.9 and any alpha1 from 1e-6 to
#: 1e-4 the plan is the tree's least colliding goal plan in 9 of 9 trees; as a bare likelihood, outweighed by
#: J1's milliseconds, in 1-5 of 9.
J3_UNIT = 100.0
#: Where J2's goal term counts: the "final" waypoint or "every" waypoint after the start.
GOAL_TERMS = ("final", "every")
#: What J1 counts of an edge's robot motions: "move" (u, the primitive's own motion) or "all" (u-, u, u+).
J1_READINGS = ("move", "all")
#: How J2's reliability term reads Pr(X_oi): "transition" (one step of the edge's model from the parent's
#: predicted state) or "particles" (the vertex's particle set, carried along the path from the root).
J2_READINGS = ("transition", "particles")
#: Tolerance of J2's reliability term around each predicted state: 6 cm, any heading (one-step unreliability
#: U0 0.000, U1 0.014, U2 0.63 with the paper's models), chosen on seeds 0-9 from 4-8 cm (docs: decisions).
TOLERANCE = ToleranceRegion(0.06)
#: Goal region: within 15 cm, any heading. The primitives' rotation is tied to their translation (U1
#: turns about 4.9 rad in 27 cm), so the heading at the goal follows from the path rather than being
#: steered; pass a ToleranceRegion with a smaller angle to ask for it.
GOAL_REGION = ToleranceRegion(0.15)


@numba.njit(cache=True, nogil=True)
def _fractions(particles, weights, targets, radius, angle):  # pragma: no cover - compiled
    """Weighted fraction of each vertex's particles within (radius, angle) of its target, without temporaries.

    Serial on purpose: numba's parallel (OpenMP) layer aborts processes forked after it ran (process pools).
    Positions in float32 like the stored particles (as ToleranceRegion.contains computes them), weights summed
    in float64 (as ToleranceRegion.fraction); no branch in the loop over the particles (measured about 1.5x
    faster than the loop with branches, 250,000 x 64 particles).

    particles (n, P, 3) float32, weights (n, P) float32, targets (n, 3) or (1, 3) float64 -> (n,) float64.
    """
    n, P = weights.shape
    out = np.empty(n)
    r2 = np.float32(radius * radius)
    step = 1 if targets.shape[0] > 1 else 0
    for i in range(n):
        t = targets[i * step]
        tx, ty = np.float32(t[0]), np.float32(t[1])
        inside = total = 0.0
        if angle >= np.pi:
            for j in range(P):
                w = np.float64(weights[i, j])
                dx, dy = particles[i, j, 0] - tx, particles[i, j, 1] - ty
                total += w
                inside += w if dx * dx + dy * dy <= r2 else 0.0
        else:
            for j in range(P):
                w = np.float64(weights[i, j])
                dx, dy = particles[i, j, 0] - tx, particles[i, j, 1] - ty
                total += w
                d = (particles[i, j, 2] - t[2] + np.pi) % (2.0 * np.pi) - np.pi
                inside += w if dx * dx + dy * dy <= r2 and abs(d) <= angle else 0.0
        out[i] = inside / total
    return out


def region_fraction(tree: Tree, region: ToleranceRegion, targets: ArrayLike) -> FloatArray:
    """Weighted fraction of every vertex's particles within ``region`` of ``targets`` ((n, 3) or one (3,)), (n,).

    The same numbers as ``region.fraction(tree.particles, targets, tree.weights)``, compiled: several times faster
    on a 250,000 x 64 tree, with no (n, P) temporaries.
    """
    t = np.atleast_2d(np.asarray(targets, dtype=np.float64))
    return _fractions(tree.particles, tree.weights, t, float(region.radius), float(region.angle))


def non_dominated(points: ArrayLike) -> NDArray[np.bool_]:
    """Which rows of ``points`` (m, k), objectives to minimize, no other row dominates (the Pareto front).

    Row j dominates row i when it is no worse in every objective and better in one.
    """
    q = np.asarray(points, dtype=float)
    if q.ndim != 2:
        raise TailkitError(f"points must be an (m, k) array of objectives, got shape {q.shape}")
    front = np.ones(len(q), bool)
    for i in np.argsort(q[:, 0], kind="stable"):
        if front[i]:
            dominated = np.all(q[i] <= q, axis=1) & np.any(q[i] < q, axis=1)
            front &= ~dominated
    return front


def check_alpha(alpha: ArrayLike) -> FloatArray:
    """Preferences (alpha1, alpha2) or (alpha1, alpha2, alpha3) -> (3,), each in [0, 1], summing to 1."""
    a = np.asarray(alpha, dtype=float).ravel()
    if a.size == 2:
        a = np.r_[a, 1.0 - a.sum()]
    if a.size != 3 or not np.all(np.isfinite(a)):
        raise TailkitError(f"alpha must be (alpha1, alpha2) or (alpha1, alpha2, alpha3), got {alpha!r}")
    if np.any(a < -1e-12) or np.any(a > 1 + 1e-12) or abs(a.sum() - 1.0) > 1e-9:
        raise TailkitError(
            f"alpha values must lie in [0, 1] and sum to 1 (alpha3 = 1 - alpha1 - alpha2), got {a.tolist()}"
        )
    return np.clip(a, 0.0, 1.0)


def step_unreliability(covs: ArrayLike, tolerance: ToleranceRegion = TOLERANCE) -> FloatArray:
    """J2's reliability term of one step read per transition: 1 - P(a step of covariance ``cov`` lands within
    ``tolerance`` of its prediction), (m,) for covariances (m, 3, 3) (one a primitive)."""
    c = np.asarray(covs, dtype=float).reshape(-1, 3, 3)
    return 1.0 - gaussian_region_probability(np.zeros((len(c), 3)), c, np.zeros(3), tolerance)


def _transition_covariances(tree: Tree) -> FloatArray:
    """The one-step model covariances (3, 3, 3) by primitive index, from the tree's metadata (`grow_tree`)."""
    covs = tree.meta.get("transition_covariances")
    try:
        out = np.array([covs[p.name] for p in Primitive], dtype=np.float64)  # type: ignore[index]
    except (TypeError, KeyError, ValueError) as exc:
        raise TailkitError(
            "J2's per-transition reading needs the models' covariances in the tree's metadata "
            "('transition_covariances', written by grow_tree); pass j2='particles' for a tree without them"
        ) from exc
    if out.shape != (3, 3, 3) or not np.all(np.isfinite(out)):
        raise TailkitError(
            f"the tree's transition_covariances must be three finite 3 x 3 matrices, got shape {out.shape}"
        )
    return out


def _step_goal_probability(
    tree: Tree, covs: FloatArray, goal: FloatArray, region: ToleranceRegion, every: bool
) -> FloatArray:
    """P(one step of each vertex's incoming edge's model, from its parent's prediction, lands in ``region``
    around ``goal``), (n,); the root's is 1 when its state is in the region.

    The step's distribution is the model's covariance (``covs``, (3, 3, 3) by primitive) turned into the
    world (`covariance_to_world`) round the vertex's predicted state. Integrated for the vertices in the
    region (plans end there) or, when ``every``, for all within its radius plus 8 standard deviations of the
    widest model; the rest cannot reach it and get 0.
    """
    out = np.zeros(len(tree))
    out[0] = float(region.contains(tree.states[0], goal))
    reach = region.radius + (8.0 * float(np.sqrt(np.linalg.eigvalsh(covs[:, :2, :2]).max())) if every else 0.0)
    near = np.flatnonzero(np.hypot(*(tree.states[:, :2] - goal[:2]).T) <= reach)
    near = near[near > 0]
    if near.size:
        world = covariance_to_world(covs[tree.kinds[near]], tree.phis[near], tree.directions[near])
        out[near] = gaussian_region_probability(tree.states[near], world, goal, region)
    return out


@dataclass(frozen=True, eq=False)
class Plan:
    """A sequence of primitives found in a tree (index 0 is the start, one row an edge after it).

    Attributes:
        alpha: (3,) preferences used.
        nodes: (k+1,) tree vertices from the start to the final state.
        commands: the k commands (primitive, phi, direction, U0's d), in order.
        states: (k+1, 3) predicted object states; robots: (k+1, 3) robot poses after each step.
        particles: (k+1, P, 3) the particle clouds; weights: (k+1, P).
        times: (k,) execution time of each step (s).
        collisions: (k,) each step's collision likelihood (J3's terms).
        costs: the objectives J1 (ms), J2, J3 (percent) and the total J.
    """

    alpha: FloatArray
    nodes: NDArray[np.intp]
    commands: tuple[Command, ...]
    states: FloatArray
    robots: FloatArray
    particles: NDArray[np.float32]
    weights: NDArray[np.float32]
    times: FloatArray
    collisions: FloatArray
    costs: dict[str, float]

    def __len__(self) -> int:
        return len(self.commands)

    @property
    def kinds(self) -> tuple[Primitive, ...]:
        """The k primitives, in order."""
        return tuple(c.primitive for c in self.commands)

    @property
    def phis(self) -> FloatArray:
        """(k,) drag directions (rad)."""
        return np.array([c.phi for c in self.commands], dtype=float)

    @property
    def directions(self) -> NDArray[np.int8]:
        """(k,) rotation directions (+1, -1)."""
        return np.array([c.direction for c in self.commands], dtype=np.int8)

    @property
    def time(self) -> float:
        """Predicted execution time (s)."""
        return float(self.times.sum())

    @property
    def collision_likelihood(self) -> float:
        """Predicted probability that some step hits an obstacle, 1 - prod(1 - J3 terms)."""
        return float(1.0 - np.prod(1.0 - self.collisions))

    @property
    def counts(self) -> dict[str, int]:
        """How many of each primitive the plan uses."""
        return {p.name: sum(q is p for q in self.kinds) for p in Primitive}

    @property
    def spread(self) -> FloatArray:
        """Weighted standard distance (m) of each step's particles from its predicted state, (k+1,)."""
        d2 = ((self.particles[..., :2] - self.states[:, None, :2]) ** 2).sum(axis=-1)
        return np.sqrt((self.weights * d2).sum(axis=1))

    def robot_motions(self, primitive_set: PrimitiveSet) -> list[PrimitiveMotions]:
        """The robot's <u-, u, u+> of every step, as the tree planned them (deterministic robot)."""
        return [
            primitive_set.motions(c, self.states[i], self.robots[i], object_after=self.states[i + 1])
            for i, c in enumerate(self.commands)
        ]

    def to_dict(self) -> dict:
        """JSON-ready summary (SI units; J1 in ms, J3 in percent)."""
        return {
            "alpha": self.alpha.tolist(),
            "commands": [c.to_dict() for c in self.commands],
            "states": self.states.tolist(),
            "robots": self.robots.tolist(),
            "spread_m": self.spread.tolist(),
            "step_time_s": self.times.tolist(),
            "time_s": self.time,
            "collision_likelihood": self.collision_likelihood,
            "costs": self.costs,
        }


class Search:
    """Searches a tree for the cheapest plan to a goal, for any number of alpha values.

    Args:
        tree: a grown tree.
        goal: goal pose (3,).
        goal_region: where a plan must end (predicted state) and where J2's goal term counts.
        tolerance: the region around every predicted state that J2's reliability term counts.
        goal_term: "final" (J2's goal term at the last waypoint; default) or "every" (at every waypoint).
        j1: "move" (J1 counts each primitive's u; default) or "all" (u-, u and u+); `J1_READINGS`.
        j2: "transition" (Pr(X_oi), in both of J2's terms, is one step of the edge's model from the parent's
            predicted state; default) or "particles" (the vertex's particle set); `J2_READINGS`.
    """

    def __init__(
        self,
        tree: Tree,
        goal: ArrayLike,
        goal_region: ToleranceRegion = GOAL_REGION,
        tolerance: ToleranceRegion = TOLERANCE,
        goal_term: str = "final",
        j1: str = "move",
        j2: str = "transition",
    ) -> None:
        g = np.asarray(goal, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise TailkitError(f"goal must be a finite pose (x, y, theta), got {goal!r}")
        for name, value, allowed in (
            ("goal_term", goal_term, GOAL_TERMS),
            ("j1", j1, J1_READINGS),
            ("j2", j2, J2_READINGS),
        ):
            if value not in allowed:
                raise TailkitError(f"{name} must be one of {allowed}, got {value!r}")
        self.tree, self.goal, self.goal_region, self.goal_term = tree, g, goal_region, goal_term
        self.j1, self.j2 = j1, j2
        edge = tree.parents >= 0
        self.time = accumulate(tree.parents, tree.edge_time)  # s, every motion: the predicted execution time
        self.j1_time = accumulate(tree.parents, tree.edge_move_time if j1 == "move" else tree.edge_time)  # s
        if j2 == "transition":
            # The one-step probability of landing within the tolerance of the prediction: one number a primitive.
            covs = _transition_covariances(tree)
            per_edge = step_unreliability(covs, tolerance)[np.maximum(tree.kinds, 0)]
            miss = 1.0 - _step_goal_probability(tree, covs, g, goal_region, goal_term == "every")
        else:
            per_edge = 1.0 - region_fraction(tree, tolerance, tree.states)
            miss = 1.0 - region_fraction(tree, goal_region, g)
        self.accuracy = accumulate(tree.parents, np.where(edge, per_edge + (miss if goal_term == "every" else 0), 0))
        self.collision = accumulate(tree.parents, tree.edge_collision) * J3_UNIT
        # The final waypoint's goal term, when it is not already in the sum.
        self.goal_miss = miss if goal_term == "final" else np.zeros(len(tree))
        # The root is a candidate too: an object that starts in the goal region needs the empty plan.
        self.candidates = np.flatnonzero(goal_region.contains(tree.states, g))

    def objectives(self, nodes: ArrayLike | None = None) -> FloatArray:
        """(m, 3) objectives J1 (ms), J2, J3 (percent) of the plans ending at ``nodes`` (default: the candidates)."""
        idx = self.candidates if nodes is None else np.asarray(nodes, dtype=np.intp).ravel()
        return np.column_stack(
            [self.j1_time[idx] * J1_UNIT, self.accuracy[idx] + self.goal_miss[idx], self.collision[idx]]
        )

    def costs(self, alpha: ArrayLike) -> FloatArray:
        """Total cost J of the plan to every candidate vertex, (m,)."""
        return self.objectives() @ check_alpha(alpha)

    def best_node(self, alpha: ArrayLike) -> int:
        """The candidate vertex of least total cost."""
        if self.candidates.size == 0:
            raise PlanningError(
                f"no vertex of the tree ({len(self.tree)} vertices) reaches the goal region "
                f"({self.goal_region.radius} m, {self.goal_region.angle} rad around {self.goal.tolist()}); "
                "grow a larger tree or widen the goal region"
            )
        return int(self.candidates[np.argmin(self.costs(alpha))])

    def plan(self, alpha: ArrayLike) -> Plan:
        """The cheapest plan for preferences alpha."""
        a = check_alpha(alpha)
        return self.plan_to(self.best_node(a), a)

    def plan_to(self, node: int, alpha: ArrayLike) -> Plan:
        """The plan from the root to ``node``, its costs evaluated for alpha."""
        a = check_alpha(alpha)
        t = self.tree
        nodes = t.path_to(node)
        edges = nodes[1:]
        J = self.objectives([node])[0]
        return Plan(
            alpha=a,
            nodes=nodes,
            commands=tuple(t.command(int(e)) for e in edges),
            states=t.states[nodes].copy(),
            robots=t.robots[nodes].copy(),
            particles=t.particles[nodes].copy(),
            weights=t.weights[nodes].copy(),
            times=t.edge_time[edges].copy(),
            collisions=t.edge_collision[edges].copy(),
            costs={"J1": float(J[0]), "J2": float(J[1]), "J3": float(J[2]), "J": float(J @ a)},
        )
