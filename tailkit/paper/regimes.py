"""Preference regimes: which kind of plan the search picks as alpha1 moves (Fig. 8's four regimes).

Every goal plan's cost is linear in the preferences, J = alpha1 J1 + alpha2 J2 + alpha3 J3 (Eq. 2), so as
alpha1 moves the search's choice walks along the lower envelope of one straight line per plan. A *regime*
is an interval of alpha1 over which the chosen plan keeps one composition: the set of primitives it uses,
labelled like "U1" (U1 only) or "U1+U2" (a mix). `regime_map` finds the intervals on a grid of alpha1;
`best_by_label` gives the cheapest plan of each composition at one alpha, which tells how far a missing
regime is from winning: a U1-only plan beats a U2-only one at alpha1 only if it is at most
``(J2_U2 - J2_U1) / alpha1`` milliseconds slower (`time_allowance`).

Why a regime sits where it does: a plan's J1 and J2 are sums over its steps, so per metre of object travel
each primitive has a rate (`step_rate`), and two primitives cost the same per metre at one alpha1
(`tie_alpha1`). Below it the slower, more reliable primitive is cheaper a metre, above it the faster one; a
mix of the two wins only near that alpha1, where what the leftover distance and the last step cost decides.

With obstacles, `safety_trade` tells whether raising alpha3 brings a safer, slower plan. Where alpha3's
weight comes from matters (`preference`): the paper's alpha2 = 1 - alpha1 - alpha3 takes it from accuracy
alone, so a higher alpha3 can also hand the choice to a faster, less accurate plan.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tailkit.errors import TailkitError
from tailkit.motion_models import Primitive, ToleranceRegion
from tailkit.planning.search import J1_UNIT, TOLERANCE, Search, check_alpha, step_unreliability
from tailkit.primitives import PrimitiveSet
from tailkit.validation import FloatArray

#: The alpha1 grid `regime_map` scans by default: 1e-6 to 1e-2, 40 points a decade.
ALPHA1_GRID = np.logspace(-6, -2, 161)
#: Where alpha3 takes its weight from: "accuracy" (the paper: alpha2 = 1 - alpha1 - alpha3) or "both" (time
#: and accuracy in proportion, so that alpha1 : alpha2 stays as alpha1 set it).
SAFETY_FROM = ("accuracy", "both")
#: `safety_trade` counts a plan as safer when its collision likelihood is lower by at least this much.
SAFER_BY = 0.05


#: The paper's kinds of plan (Fig. 8), each with the step counts it allows: U0-only with 14-26 steps,
#: U1-only with 8-16, the U1/U2 mix with at least 2 U2 and at least 1 U1 (and no U0), U2-only with 3-5.
PAPER_KINDS = ("U0-only", "U1-only", "mix", "U2-only")
#: The regimes over alpha1 in the paper's order (Fig. 8: U0, U1, the mix, U2).
PAPER_ORDER = ("U0", "U1", "U1+U2", "U2")


def paper_kind(kinds: ArrayLike) -> str | None:
    """Which of `PAPER_KINDS` a plan with these primitive kinds (indices 0-2 or `Primitive`) is, or None."""
    k = np.asarray(kinds, dtype=int).ravel()
    n0, n1, n2 = (int(np.count_nonzero(k == p)) for p in range(3))
    if n1 == n2 == 0 and 14 <= n0 <= 26:
        return "U0-only"
    if n0 == n2 == 0 and 8 <= n1 <= 16:
        return "U1-only"
    if n0 == 0 and n1 >= 1 and n2 >= 2:
        return "mix"
    if n0 == n1 == 0 and 3 <= n2 <= 5:
        return "U2-only"
    return None


def composition(kinds: ArrayLike) -> str:
    """The label of a plan's primitive kinds (indices 0-2 or `Primitive`): "U0", "U1+U2", ...; "" when empty."""
    used = sorted({int(k) for k in np.asarray(kinds, dtype=int).ravel()})
    if any(k not in (0, 1, 2) for k in used):
        raise TailkitError(f"primitive kinds must be 0, 1 or 2 (U0, U1, U2), got {used}")
    return "+".join(Primitive(k).name for k in used)


def candidate_labels(search: Search) -> list[str]:
    """The composition of the plan to every candidate vertex of ``search`` (its goal plans), in order."""
    tree = search.tree
    return [composition(tree.kinds[tree.path_to(int(n))[1:]]) for n in search.candidates]


@dataclass(frozen=True)
class Regime:
    """An interval of alpha1 over which the chosen plan keeps one composition.

    Attributes:
        low, high: the interval's ends, as grid values of alpha1 (both chosen with this composition).
        label: the composition ("U0", "U1+U2", ...).
        nodes: the goal vertices chosen inside the interval, in order of first choice.
    """

    low: float
    high: float
    label: str
    nodes: tuple[int, ...]


def _alphas(alpha1: FloatArray, alpha3: float) -> FloatArray:
    a = np.column_stack([alpha1, 1.0 - alpha1 - alpha3, np.full(alpha1.shape, alpha3)])
    for row in a:
        check_alpha(row)
    return a


def regime_map(search: Search, alpha1: ArrayLike | None = None, alpha3: float = 0.0) -> list[Regime]:
    """The regimes of the search's choice over ``alpha1`` (increasing grid; default `ALPHA1_GRID`).

    alpha2 = 1 - alpha1 - alpha3 at every grid point. Raises PlanningError when no plan reaches the goal.
    """
    grid = ALPHA1_GRID if alpha1 is None else np.asarray(alpha1, dtype=float).ravel()
    if grid.size == 0 or np.any(np.diff(grid) <= 0):
        raise TailkitError("alpha1 must be a non-empty, increasing grid of preferences")
    search.best_node((grid[0], 1.0 - grid[0] - alpha3, alpha3))  # a clear error when there is no goal plan
    chosen = np.argmin(search.objectives() @ _alphas(grid, alpha3).T, axis=0)
    labels = candidate_labels(search)
    out: list[Regime] = []
    start = 0
    for i in range(1, grid.size + 1):
        if i == grid.size or labels[chosen[i]] != labels[chosen[start]]:
            nodes = tuple(int(search.candidates[c]) for c in dict.fromkeys(chosen[start:i].tolist()))
            out.append(Regime(float(grid[start]), float(grid[i - 1]), labels[chosen[start]], nodes))
            start = i
    return out


def best_by_label(search: Search, alpha: ArrayLike) -> dict[str, dict[str, float]]:
    """The cheapest goal plan of every composition at preferences ``alpha``.

    Returns {label: {"node", "steps", "time_s", "J1", "J2", "J3", "J"}}, J1 in ms, sorted by J.
    """
    a = check_alpha(alpha)
    J = search.objectives()
    cost = J @ a
    labels = np.array(candidate_labels(search), dtype=object)
    out = {}
    for label in dict.fromkeys(labels.tolist()):
        idx = np.flatnonzero(labels == label)
        b = int(idx[np.argmin(cost[idx])])
        node = int(search.candidates[b])
        out[label] = {
            "node": node,
            "steps": len(search.tree.path_to(node)) - 1,
            "time_s": float(J[b, 0] / J1_UNIT),
            "J1": float(J[b, 0]),
            "J2": float(J[b, 1]),
            "J3": float(J[b, 2]),
            "J": float(cost[b]),
        }
    return dict(sorted(out.items(), key=lambda kv: kv[1]["J"]))


def lower_hull(points: ArrayLike) -> NDArray[np.intp]:
    """The rows of ``points`` (m, 2), (J1, J2) of goal plans, that some alpha1 in (0, 1) picks with alpha3 = 0.

    Minimizing alpha1 J1 + (1 - alpha1) J2 picks a vertex of the lower-left convex hull; the result lists
    those rows from the least J1 (the largest alpha1) to the least J2 (the smallest). A plan above the hull
    (a mix above the line joining a U1-only and a U2-only plan, say) is chosen by no alpha.
    """
    q = np.asarray(points, dtype=float)
    if q.ndim != 2 or q.shape[1] != 2 or not np.all(np.isfinite(q)):
        raise TailkitError(f"points must be a finite (m, 2) array of (J1, J2), got shape {q.shape}")
    if len(q) == 0:
        return np.zeros(0, np.intp)
    order = np.lexsort((q[:, 1], q[:, 0]))
    hull: list[int] = []
    for i in order:
        if hull and q[i, 1] >= q[hull[-1], 1]:
            continue  # no better in J2 than a plan that is no worse in J1
        while len(hull) >= 2:
            (ax, ay), (bx, by) = q[hull[-2]], q[hull[-1]]
            if (bx - ax) * (q[i, 1] - ay) - (by - ay) * (q[i, 0] - ax) <= 0:
                hull.pop()  # the middle point lies on or above the chord
            else:
                break
        hull.append(int(i))
    return np.array(hull, np.intp)


def goal_plan_census(search: Search) -> dict[str, int]:
    """How many goal plans of ``search`` (its candidates) are of each of `PAPER_KINDS`, in all, and "other"."""
    tree = search.tree
    counts = dict.fromkeys((*PAPER_KINDS, "other"), 0)
    for n in search.candidates:
        counts[paper_kind(tree.kinds[tree.path_to(int(n))[1:]]) or "other"] += 1
    return {"goal plans": len(search.candidates), **counts}


def in_paper_order(regimes: Sequence[Regime]) -> bool:
    """Whether the regimes over alpha1 are U0, U1, the U1/U2 mix and U2, in that order and no other."""
    return tuple(r.label for r in regimes) == PAPER_ORDER


def preference(alpha1: float, alpha3: float, take: str = "accuracy") -> FloatArray:
    """The preferences (3,) for a time weight alpha1 and a safety weight alpha3, alpha3's weight taken from ``take``.

    "accuracy" gives the paper's (alpha1, 1 - alpha1 - alpha3, alpha3) (alpha2 clipped at 0); "both" gives
    ((1 - alpha3) alpha1, (1 - alpha3)(1 - alpha1), alpha3), raising safety against time and accuracy alike.
    """
    if take not in SAFETY_FROM:
        raise TailkitError(f"take must be one of {SAFETY_FROM}, got {take!r}")
    if take == "accuracy":
        a = np.array([alpha1, max(1.0 - alpha1 - alpha3, 0.0), alpha3])
        return check_alpha(a / a.sum())
    return check_alpha([(1 - alpha3) * alpha1, (1 - alpha3) * (1 - alpha1), alpha3])


def safety_trade(
    search: Search, alpha1: float, take: str = "accuracy", alpha3: ArrayLike | None = None
) -> dict[str, float | bool]:
    """What raising alpha3 from 0 does to the plan at alpha1: the safest plan it reaches and its time.

    alpha3 runs over ``alpha3`` (default 0, 0.05, ..., 0.95). Returns {"time_s", "collision"} of the plan at
    alpha3 = 0, {"safest_time_s", "safest_collision", "safest_alpha3"} of the least colliding plan reached,
    and "trades": whether some alpha3 gives a plan at least `SAFER_BY` less likely to collide and slower.
    """
    a3 = np.arange(0.0, 0.951, 0.05) if alpha3 is None else np.asarray(alpha3, dtype=float).ravel()
    plans = [search.plan(preference(alpha1, float(a), take)) for a in a3]
    base = plans[0]
    k = int(np.argmin([p.collision_likelihood for p in plans]))
    trades = any(p.collision_likelihood <= base.collision_likelihood - SAFER_BY and p.time > base.time for p in plans)
    return {
        "time_s": base.time,
        "collision": base.collision_likelihood,
        "safest_time_s": plans[k].time,
        "safest_collision": plans[k].collision_likelihood,
        "safest_alpha3": float(a3[k]),
        "trades": bool(trades),
    }


def time_allowance(best: dict[str, dict[str, float]], label: str, rival: str, alpha1: float) -> float:
    """How much slower (s) the best ``label`` plan may be than the best ``rival`` plan and still win at alpha1.

    With alpha3 = 0 the ``label`` plan wins when alpha1 dJ1 < (1 - alpha1) (J2_rival - J2_label): the
    allowance is (1 - alpha1) (J2_rival - J2_label) / alpha1, in seconds (negative: it cannot win at any time).
    ``best`` is `best_by_label`'s result.
    """
    for name in (label, rival):
        if name not in best:
            raise TailkitError(f"no goal plan of composition {name!r}; the tree has {sorted(best)}")
    if not 0 < alpha1 < 1:
        raise TailkitError(f"alpha1 must lie in (0, 1), got {alpha1}")
    return (1 - alpha1) * (best[rival]["J2"] - best[label]["J2"]) / alpha1 / J1_UNIT


@dataclass(frozen=True)
class StepRate:
    """What one step of a primitive costs and gains, as the search counts it (alpha3 = 0).

    Attributes:
        primitive: the primitive.
        travel: the model's mean object travel a step (m); U0's at its largest drag distance.
        j1: J1 a step (ms): the time of the primitive's own motion u at the paper's speeds.
        j2: J2's reliability term a step (`tailkit.planning.search.step_unreliability`).
    """

    primitive: Primitive
    travel: float
    j1: float
    j2: float

    @property
    def j1_per_metre(self) -> float:
        """J1 a metre of object travel (ms/m)."""
        return self.j1 / self.travel

    @property
    def j2_per_metre(self) -> float:
        """J2's reliability term a metre of object travel (1/m)."""
        return self.j2 / self.travel


def step_rate(
    primitive_set: PrimitiveSet, primitive: Primitive | int | str, tolerance: ToleranceRegion = TOLERANCE
) -> StepRate:
    """One step of ``primitive``: its mean travel (m), J1 (ms, its u) and J2 reliability term (`StepRate`)."""
    p = Primitive.parse(primitive)
    command = primitive_set.command(p, 0.0, 1)
    model = primitive_set.model(p, command.d)
    # u does not depend on where the robot starts: U0's and U1's begins at the grasp, U2's at the strike entry.
    motions = primitive_set.motions(command, np.zeros(3), np.array([-1.0, 0.0, 0.0]))
    travel = float(np.hypot(*model.displacement_mean(0.0, 1)[:2]))
    j2 = float(step_unreliability(model.cov, tolerance)[0])
    return StepRate(p, travel, motions.times[1] * J1_UNIT, j2)


def tie_alpha1(slow: StepRate, fast: StepRate) -> float:
    """The alpha1 (alpha2 = 1 - alpha1, alpha3 = 0) at which a metre by ``slow`` and a metre by ``fast`` cost
    the same J: alpha1 (J1_slow - J1_fast) = (1 - alpha1) (J2_fast - J2_slow), per metre. Above it the
    faster primitive is the cheaper way to cover distance."""
    dj1 = slow.j1_per_metre - fast.j1_per_metre
    dj2 = fast.j2_per_metre - slow.j2_per_metre
    if dj1 <= 0 or dj2 <= 0:
        raise TailkitError(
            f"{fast.primitive.name} must be faster and less reliable a metre than {slow.primitive.name} "
            f"(J1 {dj1:+.4g} ms/m, J2 {dj2:+.4g} /m): no alpha1 trades them"
        )
    return dj2 / (dj1 + dj2)


__all__ = [
    "ALPHA1_GRID",
    "PAPER_KINDS",
    "PAPER_ORDER",
    "goal_plan_census",
    "in_paper_order",
    "lower_hull",
    "paper_kind",
    "SAFER_BY",
    "SAFETY_FROM",
    "Regime",
    "StepRate",
    "best_by_label",
    "candidate_labels",
    "composition",
    "preference",
    "regime_map",
    "safety_trade",
    "step_rate",
    "tie_alpha1",
    "time_allowance",
]
