"""The search phase (Kim & Shell, Alg. 1 line 4; Eqs. 2-4): the cheapest plan in a tree for preferences alpha.

Objectives, accumulated over the edges of a plan (Sec. VI-B):

* J1, execution time: the robot's navigation time of every <u-, u, u+>, counted in units of 8 ms
  (``TIME_UNIT``; see below);
* J2, accuracy: for every edge 1 - Pr(particles within the tolerance of the predicted state), and once
  at the end 1 - Pr(particles within the goal region);
* J3, safety: for every edge the likelihood that the object's particles or the robot's path hit an
  obstacle.

J(X, alpha) = alpha1 J1 + alpha2 J2 + alpha3 J3 with alpha3 = 1 - alpha1 - alpha2. On a tree every vertex
has one incoming edge, so Dijkstra's algorithm from the root settles each vertex at its parent's cost
plus its edge's: `tailkit.planning.tree.accumulate` computes exactly that. The per-objective sums do not
depend on alpha; a `Search` computes them once, and each new alpha is a weighted sum and an argmin over
the vertices whose predicted state lies in the goal region: milliseconds on a 250,000-vertex tree.

Units and tolerances (our choice, as the paper does not give them). The paper's alpha1 values (0.00001
to 0.0003, with alpha2 = 1 - alpha1) weigh time against probabilities, which suggests J1 in
milliseconds. With tailkit's robot motions a U0 step takes about 6 s, a U1 step 8.6 s and a U2 step
3.3 s (the paper reports no step times); in milliseconds every boundary between regimes then falls
about eight times lower in alpha1 than in Fig. 8. Counting J1 in 8 ms units, with a 10 cm tolerance
(any heading) around predicted states and a 15 cm goal region, puts the four alpha1 values of Fig. 8
into the paper's regimes on most 250,000-vertex trees: U0 only, U1 only, then U2 (the boundaries move
with the tree's seed by a factor of about two; `benchmarks/bench_planner.py` reports the plans).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tailkit.command import Command
from tailkit.errors import PlanningError, TailkitError
from tailkit.motion_models import Primitive, ToleranceRegion
from tailkit.planning.tree import Tree, accumulate
from tailkit.primitives import PrimitiveMotions, PrimitiveSet
from tailkit.validation import FloatArray

#: J1 counts time in this unit (s): 8 ms. See the module docstring.
TIME_UNIT = 8e-3
#: Tolerance of J2's reliability term around each predicted state: 10 cm, any heading.
TOLERANCE = ToleranceRegion(0.10)
#: Goal region: within 15 cm, any heading. The primitives' rotation is tied to their translation (U1
#: turns about 4.9 rad in 27 cm), so the heading at the goal follows from the path rather than being
#: steered; pass a ToleranceRegion with a smaller angle to ask for it.
GOAL_REGION = ToleranceRegion(0.15)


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
        costs: the objectives J1 (in the search's time unit, default 8 ms), J2, J3 and the total J.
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
        """JSON-ready summary (SI units; J1 in the search's time unit)."""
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
        goal_region: where a plan must end (predicted state) and where J2's goal term counts particles.
        tolerance: the region around every predicted state that J2's reliability term counts particles in.
        time_unit: the unit J1 counts time in (s); default 8 ms (see the module docstring).
    """

    def __init__(
        self,
        tree: Tree,
        goal: ArrayLike,
        goal_region: ToleranceRegion = GOAL_REGION,
        tolerance: ToleranceRegion = TOLERANCE,
        time_unit: float = TIME_UNIT,
    ) -> None:
        g = np.asarray(goal, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise TailkitError(f"goal must be a finite pose (x, y, theta), got {goal!r}")
        if not np.isfinite(time_unit) or time_unit <= 0:
            raise TailkitError(f"time_unit must be > 0 s, got {time_unit!r}")
        self.tree, self.goal, self.goal_region, self.time_unit = tree, g, goal_region, float(time_unit)
        self.time = accumulate(tree.parents, tree.edge_time)  # s
        reliable = tolerance.fraction(tree.particles, tree.states, tree.weights)
        self.accuracy = accumulate(tree.parents, np.where(tree.parents >= 0, 1.0 - reliable, 0.0))
        self.collision = accumulate(tree.parents, tree.edge_collision)
        self.goal_miss = 1.0 - goal_region.fraction(tree.particles, g, tree.weights)
        self.candidates = np.flatnonzero(goal_region.contains(tree.states, g))
        self.candidates = self.candidates[self.candidates > 0]

    def objectives(self, nodes: ArrayLike | None = None) -> FloatArray:
        """(m, 3) objectives J1 (time units), J2, J3 of the plans ending at ``nodes`` (default: the candidates)."""
        idx = self.candidates if nodes is None else np.asarray(nodes, dtype=np.intp)
        return np.column_stack(
            [self.time[idx] / self.time_unit, self.accuracy[idx] + self.goal_miss[idx], self.collision[idx]]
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
