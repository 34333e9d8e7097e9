"""Matplotlib figures for the notebooks, the demo and the command line.

Every function draws on a given ``ax`` (or makes a figure when ``ax`` is None) and returns the axes, so
notebooks can compose them. Coordinates are metres; colours follow the paper's Fig. 7: green for the
initialization motion u-, purple for the moving motion u, orange for the termination motion u+.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.patches import Circle as CirclePatch
from matplotlib.patches import FancyArrowPatch
from matplotlib.patches import Polygon as PolygonPatch
from matplotlib.patches import Rectangle as RectanglePatch
from numpy.typing import ArrayLike

from tailkit.motion_models import Primitive
from tailkit.paper.regimes import (
    ALPHA1_GRID,
    PAPER_KINDS,
    candidate_labels,
    composition,
    lower_hull,
    paper_kind,
    regime_map,
)
from tailkit.planning.search import Plan, Search, non_dominated
from tailkit.planning.tree import Tree
from tailkit.primitives import PrimitiveMotions, PrimitiveSet
from tailkit.pulley import DragProfile, tensions
from tailkit.system import TailSystem
from tailkit.world import Circle, Polygon, Rectangle, World

if TYPE_CHECKING:  # only for hints: importing the plots does not pull in the simulation
    from tailkit.paper.experiments import Summary, Trial, TrialResult
    from tailkit.sim.free_body import PulleyRun
    from tailkit.trajectory import Trajectory

MOTION_COLOURS = {"init": "tab:green", "move": "tab:purple", "term": "tab:orange"}
PRIMITIVE_COLOURS = {"U0": "0.45", "U1": "tab:green", "U2": "tab:pink"}
#: Fig. 8's colours for the paper's kinds of plan (gray, green, sky blue, magenta) and the rest.
KIND_COLOURS = {"U0-only": "0.35", "U1-only": "tab:green", "mix": "deepskyblue", "U2-only": "magenta", None: "0.85"}


def plan_title(plan: Plan) -> str:
    """A plan's kind (`tailkit.paper.regimes.paper_kind`, else its composition) and its counts, e.g.
    "U1-only: 14 U1" or "U0+U1+U2: 2 U0 + 3 U1 + 2 U2"."""
    kind = paper_kind(plan.kinds) or composition(plan.kinds) or "empty"
    return f"{kind}: " + " + ".join(f"{n} {p}" for p, n in plan.counts.items() if n)


def _axes(ax: Axes | None, figsize: tuple[float, float] = (6, 5)) -> Axes:
    if ax is None:
        _, ax = plt.subplots(figsize=figsize)
    return ax


def plot_world(world: World, ax: Axes | None = None) -> Axes:
    """The arena outline and its obstacles (black), equal aspect."""
    ax = _axes(ax)
    xmin, ymin, xmax, ymax = world.bounds
    ax.add_patch(RectanglePatch((xmin, ymin), xmax - xmin, ymax - ymin, fill=False, lw=1.5, ec="k"))
    for ob in world.obstacles:
        if isinstance(ob, Circle):
            ax.add_patch(CirclePatch(tuple(ob.center), ob.radius, color="k"))
        elif isinstance(ob, (Rectangle, Polygon)):
            verts = ob.corners if isinstance(ob, Rectangle) else ob.vertices
            ax.add_patch(PolygonPatch(np.asarray(verts), closed=True, color="k"))
    ax.set_xlim(xmin - 0.1, xmax + 0.1)
    ax.set_ylim(ymin - 0.1, ymax + 0.1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    return ax


def plot_object(pose: ArrayLike, radius: float, ax: Axes | None = None, color: str = "tab:blue", **kw) -> Axes:
    """The cylinder at pose (x, y, theta) with a red line showing its orientation (as in Fig. 9)."""
    ax = _axes(ax)
    x, y, th = np.asarray(pose, dtype=float)
    ax.add_patch(CirclePatch((x, y), radius, fill=False, ec=color, lw=1.5, **kw))
    ax.plot([x, x + radius * np.cos(th)], [y, y + radius * np.sin(th)], color="red", lw=1.5)
    ax.set_aspect("equal")
    return ax


def _robot_arrow(ax: Axes, color: str) -> FancyArrowPatch:
    arrow = FancyArrowPatch((0, 0), (0, 0), arrowstyle="-|>", mutation_scale=12, color=color)
    ax.add_patch(arrow)
    return arrow


def _aim(arrow: FancyArrowPatch, pose: ArrayLike, size: float) -> None:
    x, y, th = np.asarray(pose, dtype=float)
    arrow.set_positions((x, y), (x + size * np.cos(th), y + size * np.sin(th)))


def plot_robot(pose: ArrayLike, ax: Axes | None = None, size: float = 0.12, color: str = "k") -> Axes:
    """The robot as an arrow of length ``size`` (m) at pose (x, y, theta)."""
    ax = _axes(ax)
    _aim(_robot_arrow(ax, color), pose, size)
    return ax


class MotionsArtists:
    """The artists of `plot_motions`, made once on ``ax`` and changed in place by `update` (live sliders).

    One line each for u- (green), u (purple) and u+ (orange), and the robot's start and end arrows;
    ``animated=True`` marks them for `tailkit.viz.live.LivePlot`'s blitting.
    """

    NAMES = {"init": "u- (init)", "move": "u (move)", "term": "u+ (term)"}

    def __init__(self, ax: Axes, label: bool = True, animated: bool = False) -> None:
        self.ax, self.label = ax, label
        self.lines = {
            key: ax.plot([], [], color=MOTION_COLOURS[key], lw=2.5 if key == "move" else 1.5)[0] for key in self.NAMES
        }
        self.start, self.end = _robot_arrow(ax, "0.3"), _robot_arrow(ax, "k")
        for artist in (*self.lines.values(), self.start, self.end):
            artist.set_animated(animated)
        ax.set_aspect("equal")

    def update(self, motions: PrimitiveMotions, step: float = 0.02) -> None:
        """Show ``motions``: a motion that is absent (U1's u+) is emptied and left out of the legend."""
        for key, line in self.lines.items():
            path = getattr(motions, key)
            xy = np.empty((0, 2)) if path is None else path.sample(step)
            reverse = path is not None and bool(np.all(path.lengths <= 0))
            line.set_data(xy[:, 0], xy[:, 1])
            # u is drawn over u- and a forward u+ (which often retraces U2's strike circle); a reverse u+
            # runs back along u, so it is drawn dashed on top.
            line.set_linestyle("--" if reverse else "-")
            line.set_zorder(4 if reverse else 3 if key == "move" else 2)
            line.set_label(self.NAMES[key] if self.label and path is not None else f"_{key}")
        _aim(self.start, motions.init.start, 0.12)
        _aim(self.end, motions.robot_end, 0.12)


def plot_motions(motions: PrimitiveMotions, ax: Axes | None = None, step: float = 0.02, label: bool = True) -> Axes:
    """A primitive's robot paths u- (green), u (purple) and u+ (orange); reverse motion dashed."""
    ax = _axes(ax)
    MotionsArtists(ax, label).update(motions, step)
    ax.relim()
    ax.autoscale_view()
    return ax


def plot_samples(
    samples: ArrayLike,
    ax: Axes | None = None,
    color: str = "tab:blue",
    label: str | None = None,
    headings: bool = False,
    **kw,
) -> Axes:
    """A cloud of object poses (n, 3) as points, optionally with short heading ticks."""
    ax = _axes(ax)
    s = np.asarray(samples, dtype=float)
    ax.scatter(s[:, 0], s[:, 1], s=kw.pop("s", 4), color=color, alpha=kw.pop("alpha", 0.35), label=label, **kw)
    if headings:
        u, v = np.cos(s[:, 2]), np.sin(s[:, 2])
        ax.quiver(s[:, 0], s[:, 1], u, v, color="red", scale=40, width=0.002, alpha=0.5)
    ax.set_aspect("equal")
    return ax


def plot_covariance(
    mean: ArrayLike,
    cov: ArrayLike,
    ax: Axes | None = None,
    nsigma: Iterable[float] = (1, 2, 3),
    color: str = "k",
) -> Axes:
    """Ellipses of the (x, y) block of a covariance at ``nsigma`` standard deviations around ``mean``."""
    ax = _axes(ax)
    m = np.asarray(mean, dtype=float)[:2]
    w, V = np.linalg.eigh(np.asarray(cov, dtype=float)[:2, :2])
    t = np.linspace(0, 2 * np.pi, 100)
    circle = np.stack([np.cos(t), np.sin(t)])
    for k in nsigma:
        e = (V * (k * np.sqrt(np.clip(w, 0, None)))) @ circle
        ax.plot(m[0] + e[0], m[1] + e[1], color=color, lw=1)
    return ax


class DragProfileArtists:
    """The artists of `plot_drag_profile`, made once on two axes and changed in place by `update`.

    ``animated=True`` marks the artists that change for `tailkit.viz.live.LivePlot`'s blitting.
    """

    def __init__(self, axes: Sequence[Axes], animated: bool = False) -> None:
        a, b = self.axes = tuple(axes)
        self.lines = {
            "object_travel": a.plot([], [], lw=4, alpha=0.5, label="object travel")[0],
            "right_length": a.plot([], [], label="right side length $L_R$")[0],
            "left_length": a.plot([], [], label="left side length $L_L$")[0],
            "T_L": b.plot([], [], label="$T_L$")[0],
            "T_R": b.plot([], [], label="$T_R$")[0],
            "F_r": b.plot([], [], label="$F_r$ (robot)")[0],
        }
        self.slip_length = a.axhline(0.0, color="0.5", ls=":", label="$L_{min}$ (computed)")
        self.phase1 = [ax.axvspan(0, 0, color="tab:green", alpha=0.08, label="phase 1 (pulley)") for ax in axes]
        self.limit = [ax.axvline(0, color="tab:red", ls="--", label="U0 limit $L - L_{min}$") for ax in axes]
        for ax in axes:
            ax.set_xlabel("robot travel (m)")
            ax.legend(fontsize=8)
        a.set_ylabel("m")
        b.set_ylabel("N")
        for artist in (*self.lines.values(), self.slip_length, *self.phase1, *self.limit):
            artist.set_animated(animated)

    def update(self, profile: DragProfile, system: TailSystem) -> None:
        """Show ``profile`` of ``system``; the U0 limit L - L_min uses the computed L_min of the profile."""
        s = profile.robot_travel
        for key, line in self.lines.items():
            line.set_data(s, getattr(profile, key))
        self.slip_length.set_ydata([profile.slip_length] * 2)
        for span, line in zip(self.phase1, self.limit, strict=True):
            span.set_width(profile.slip_travel)
            line.set_xdata([system.L - profile.slip_length] * 2)


def plot_drag_profile(profile: DragProfile, system: TailSystem, axes: tuple[Axes, Axes] | None = None):
    """The two frictional phases: travel and tail lengths (left), tensions and robot force (right)."""
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(11, 4))
    DragProfileArtists(axes).update(profile, system)
    for ax in axes:
        ax.relim()
        ax.autoscale_view()
    return axes


def plot_free_body(system: TailSystem, left_length: float, capstan: bool = False, ax: Axes | None = None) -> Axes:
    """The free-body diagram of Fig. 3: object, tail sides and robot, forces labelled in mN.

    Arrow lengths are proportional to the forces; the drag direction is +x.
    """
    ax = _axes(ax, (8, 3.2))
    t = tensions(system, left_length, capstan=capstan)
    r = system.r
    robot_x = r + left_length
    ax.add_patch(CirclePatch((0, 0), r, fill=False, lw=2))
    ax.text(0, 0, "object", ha="center", va="center", fontsize=8)
    ax.add_patch(RectanglePatch((robot_x, r - 0.04), 0.14, 0.08, color="0.35"))
    ax.text(robot_x + 0.07, r, "robot", ha="center", va="center", color="w", fontsize=8)
    ax.plot([0, robot_x], [r, r], color="tab:brown", lw=3, solid_capstyle="butt")  # left side
    ax.plot([0, 0.45], [-r, -r], color="tab:brown", lw=3, solid_capstyle="butt")  # right side, on the floor
    ax.text(0.45, -r - 0.025, "right side held by the floor", ha="right", va="top", fontsize=8, color="tab:brown")
    scale = 0.22 / max(float(t.F_o), 1e-12)

    def arrow(x, y, f, text, color, dy):
        ax.annotate("", (x + f * scale, y), (x, y), arrowprops={"arrowstyle": "-|>", "color": color, "lw": 2})
        ax.text(
            x + 0.5 * f * scale,
            y + dy,
            f"{text} = {abs(f) * 1000:.1f} mN",
            color=color,
            fontsize=9,
            ha="center",
            va="bottom" if dy > 0 else "top",
        )

    arrow(0.0, r + 0.005, float(t.T_L), "$T_L$", "tab:blue", 0.012)
    arrow(0.0, -r - 0.005, float(t.T_R), "$T_R$", "tab:orange", -0.05)
    arrow(-r, 0.0, -float(t.F_o), "$F_o$", "tab:red", 0.012)
    arrow(robot_x + 0.14, r, float(t.F_r), "$F_r$", "k", 0.012)
    ax.set_aspect("equal")
    ax.set_xlim(-0.35, robot_x + 0.5)
    ax.set_ylim(-0.2, 0.2)
    ax.set_xlabel("x (m), drag direction")
    ax.set_yticks([])
    ax.set_title(f"left side {left_length:.2f} m, " + ("capstan" if capstan else "ideal pulley"), fontsize=10)
    return ax


def plot_tree(
    tree: Tree, ax: Axes | None = None, max_edges: int = 60_000, rng: np.random.Generator | None = None
) -> Axes:
    """The tree's edges (object transitions) coloured by primitive; at most ``max_edges`` drawn (a random subset)."""
    ax = _axes(ax)
    idx = np.arange(1, len(tree))
    if len(idx) > max_edges:
        idx = np.sort((rng or np.random.default_rng(0)).choice(idx, max_edges, replace=False))
    for p in Primitive:
        m = idx[tree.kinds[idx] == p]
        if m.size == 0:
            continue
        seg = np.stack([tree.states[tree.parents[m], :2], tree.states[m, :2]], axis=1)
        ax.add_collection(
            LineCollection(
                seg,  # type: ignore[arg-type]
                colors=PRIMITIVE_COLOURS[p.name],
                linewidths=0.3,
                alpha=0.35,
                label=f"{p.name} edges",
                rasterized=True,
            )
        )
    ax.set_aspect("equal")
    ax.autoscale_view()
    return ax


def plot_plan(
    plan: Plan,
    primitive_set: PrimitiveSet,
    world: World | None = None,
    ax: Axes | None = None,
    goal: ArrayLike | None = None,
    robot_paths: bool = True,
    label: str | None = None,
) -> Axes:
    """A plan: object states joined in the primitives' colours, particle clouds, and the robot's paths."""
    ax = _axes(ax)
    if world is not None:
        plot_world(world, ax)
    if robot_paths:
        for m in plan.robot_motions(primitive_set):
            plot_motions(m, ax, label=False)
    for i, p in enumerate(plan.kinds):
        a, b = plan.states[i], plan.states[i + 1]
        ax.plot(
            [a[0], b[0]],
            [a[1], b[1]],
            "-",
            color=PRIMITIVE_COLOURS[p.name],
            lw=3,
            zorder=5,
            label=(label or "plan") if i == 0 else None,
        )
        plot_samples(plan.particles[i + 1], ax, color=PRIMITIVE_COLOURS[p.name], s=2, alpha=0.3)
    for state in plan.states:
        plot_object(state, primitive_set.system.r, ax, color="k")
    if goal is not None:
        g = np.asarray(goal, dtype=float)
        ax.plot(g[0], g[1], "*", color="gold", ms=14, mec="k", zorder=6, label="goal")
    return ax


def plot_pareto(search: Search, plan: Plan | None = None, ax: Axes | None = None, safety: bool | None = None) -> Axes:
    """The goal plans of one tree: time (s) against J2 (and J3, in colour), their front, and ``plan`` marked.

    Args:
        search: the tree's search; its candidates are the plans shown.
        plan: the plan to mark (e.g. the slider's), at its J1 and J2.
        ax: axes to draw on.
        safety: include J3 in the front and colour the points by it (default: when the tree's world has
            obstacles).
    """
    ax = _axes(ax)
    J = search.objectives()
    if safety is None:
        safety = bool(search.tree.meta.get("world", {}).get("obstacles", 0))
    cols = [0, 1, 2] if safety else [0, 1]
    front = non_dominated(J[:, cols])
    t = J[:, 0] / 1e3  # J1 is ms
    kw = {"c": J[:, 2], "cmap": "viridis"} if safety else {"color": "0.7"}
    pts = ax.scatter(t, J[:, 1], s=6, alpha=0.5, label="goal plans", **kw)
    if safety:
        ax.figure.colorbar(pts, ax=ax, label="J3 (collision likelihood in %, summed)")
    order = np.argsort(t[front])
    ax.plot(t[front][order], J[front, 1][order], "o-", color="tab:red", ms=4, lw=1, label="non-dominated")
    if plan is not None:
        ax.plot(
            plan.costs["J1"] / 1e3, plan.costs["J2"], "*", color="gold", ms=16, mec="k", zorder=6, label="this plan"
        )
    ax.set_xlabel("time J1 counts (s)")
    ax.set_ylabel("J2 (accuracy cost)")
    ax.legend(loc="upper right", fontsize=8)
    return ax


class PlanArtists:
    """A plan on ``ax``, made once and changed in place by `update` (live sliders): the object's path in the
    primitives' colours, its waypoints, and the robot's paths (grey). The world and the goal are drawn once."""

    def __init__(self, ax: Axes, primitive_set: PrimitiveSet, world: World, goal: ArrayLike, animated: bool = True):
        self.ax, self.primitive_set = ax, primitive_set
        plot_world(world, ax)
        g = np.asarray(goal, dtype=float)
        ax.plot(g[0], g[1], "*", color="gold", ms=14, mec="k", zorder=6, label="goal")
        self.robot = ax.plot([], [], color="0.6", lw=0.8, zorder=2)[0]
        self.paths = {
            p.name: ax.plot([], [], color=c, lw=3, zorder=5, label=p.name)[0]
            for p, c in ((Primitive(i), PRIMITIVE_COLOURS[Primitive(i).name]) for i in range(3))
        }
        self.points = ax.plot([], [], "o", color="k", ms=4, zorder=6)[0]
        for a in (self.robot, *self.paths.values(), self.points, ax.title):
            a.set_animated(animated)
        ax.legend(loc="upper right", fontsize=8)
        self._shown: tuple | None = None  # what identifies the plan drawn last

    def update(self, plan: Plan, title: str = "") -> None:
        """Show ``plan`` (and ``title`` above it)."""
        self.ax.set_title(title)
        shown = (plan.states.tobytes(), plan.robots.tobytes(), plan.kinds)
        if shown == self._shown:
            # A slider step that keeps the plan keeps its paths: sampling the robot's took 20 ms of a step.
            return
        self._shown = shown
        robot = [np.vstack([m.sample(0.03)[:, :2], [np.nan, np.nan]]) for m in plan.robot_motions(self.primitive_set)]
        xy = np.vstack(robot) if robot else np.empty((0, 2))
        self.robot.set_data(xy[:, 0], xy[:, 1])
        for name, line in self.paths.items():
            seg = [
                np.vstack([plan.states[i, :2], plan.states[i + 1, :2], [np.nan, np.nan]])
                for i, p in enumerate(plan.kinds)
                if p.name == name
            ]
            xy = np.vstack(seg) if seg else np.empty((0, 2))
            line.set_data(xy[:, 0], xy[:, 1])
        self.points.set_data(plan.states[:, 0], plan.states[:, 1])


class HullArtists:
    """Every goal plan of ``search`` at (J1 s, J2), coloured by the paper's kind (`KIND_COLOURS`), the lower
    convex hull of those points (`tailkit.paper.regimes.lower_hull`: the only plans some alpha1 picks),
    and a marker `update` moves to the slider's plan."""

    def __init__(self, ax: Axes, search: Search, animated: bool = True) -> None:
        self.ax = ax
        J = search.objectives()
        t = search.tree
        kinds = [paper_kind(t.kinds[t.path_to(int(n))[1:]]) for n in search.candidates]
        for kind in (None, *PAPER_KINDS):
            m = np.array([k == kind for k in kinds], bool)
            if m.any():
                ax.scatter(
                    J[m, 0] / 1e3,
                    J[m, 1],
                    s=7 if kind else 4,
                    color=KIND_COLOURS[kind],
                    zorder=3 if kind else 2,
                    label=kind or "other goal plans",
                )
        hull = lower_hull(J[:, :2])
        ax.plot(J[hull, 0] / 1e3, J[hull, 1], "-", color="k", lw=1, zorder=4, label="lower convex hull")
        self.marker = ax.plot([], [], "*", color="gold", ms=16, mec="k", zorder=6, label="this plan")[0]
        self.marker.set_animated(animated)
        ax.set_xlabel("time J1 counts (s)")
        ax.set_ylabel("J2 (accuracy cost)")
        ax.legend(loc="upper right", fontsize=8)

    def update(self, plan: Plan) -> None:
        """Mark ``plan``."""
        self.marker.set_data([plan.costs["J1"] / 1e3], [plan.costs["J2"]])


def plot_regimes(
    search: Search,
    ax: Axes | None = None,
    alpha1: ArrayLike | None = None,
    marks: Sequence[float] = (),
    span: float = 12.0,
) -> Axes:
    """How far the cheapest plan of each composition is from the optimum, over alpha1 (alpha3 = 0).

    Every plan's J is a line in alpha1 and the search picks the lowest; each composition's curve is its
    cheapest plan's J minus the optimum's, so the winner lies on zero. The band on top shows which
    composition wins where (`regime_map`); ``marks`` (e.g. the paper's alpha1 values) are dashed lines and
    ``span`` is the height of the axis (units of J).
    """
    ax = _axes(ax, (8, 4.5))
    grid = ALPHA1_GRID if alpha1 is None else np.asarray(alpha1, dtype=float)
    J = search.objectives()
    cost = J[:, :2] @ np.vstack([grid, 1 - grid])  # (m, g)
    excess = cost - cost.min(axis=0)
    labels = np.array(candidate_labels(search), dtype=object)
    colours = dict(PRIMITIVE_COLOURS, **{"U1+U2": "tab:cyan"})
    for i, label in enumerate(dict.fromkeys(sorted(labels.tolist()))):
        pure = "+" not in label
        ax.plot(
            grid,
            excess[labels == label].min(axis=0),
            color=colours.get(label, f"C{i}"),
            lw=2.2 if pure else 1.0,
            ls="-" if pure else ":",
            label=label,
        )
    for regime in regime_map(search, grid):
        ax.axvspan(regime.low, regime.high, ymin=0.95, ymax=1.0, color=colours.get(regime.label, "0.85"), lw=0)
    for a1 in marks:
        ax.axvline(a1, color="k", ls="--", lw=0.8)
    ax.set_xscale("log")
    ax.set_ylim(-0.3, span)
    ax.set_xlabel("alpha1 (alpha2 = 1 - alpha1)")
    ax.set_ylabel("J above the optimum's")
    ax.legend(fontsize=8, ncol=4, loc="upper center", bbox_to_anchor=(0.5, 0.94))
    return ax


def plot_pulley_run(run: PulleyRun, axes: tuple[Axes, Axes] | None = None) -> tuple[Axes, Axes]:
    """The free-body experiment (`tailkit.sim.free_body`): object vs robot travel, and the right side's slip.

    Left: object travel against robot travel with the ideal pulley's slope 1/2. Right: the free end's
    travel against the length of the tail's right side, with the slip onset and L_min marked.
    """
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(11, 4))
    a, b = axes
    a.plot(run.robot_travel, run.object_travel, lw=2, label="simulated object")
    a.plot(run.robot_travel, 0.5 * run.robot_travel, "k--", lw=1, label="ideal pulley (1/2)")
    k = run.slip_index()
    a.axvline(run.robot_travel[k], color="tab:red", lw=1, label="right side slips")
    a.set_xlabel("robot travel (m)")
    a.set_ylabel("object travel (m)")
    a.set_title(f"phase 1 ratio {run.ratio():.3f}")
    a.legend(fontsize=8)
    b.plot(run.right_length, run.end_travel * 100, ".-", ms=3)
    b.axvline(run.slip_onset(), color="tab:red", lw=1, label=f"slip onset {run.slip_onset():.3f} m")
    b.axvline(run.l_min, color="k", ls="--", lw=1, label=f"L_min (capstan) {run.l_min:.3f} m")
    b.invert_xaxis()
    b.set_xlabel("right side of the tail (m)")
    b.set_ylabel("free end travel (cm)")
    b.legend(fontsize=8)
    return a, b


def plot_execution(
    plan: Plan,
    trajectory: Trajectory,
    primitive_set: PrimitiveSet,
    world: World | None = None,
    ax: Axes | None = None,
    goal: ArrayLike | None = None,
) -> Axes:
    """A plan (its predicted states) beside what happened: the object's and robot's simulated paths."""
    ax = plot_plan(plan, primitive_set, world, ax, goal=goal, robot_paths=False, label="plan")
    plot_trajectory(trajectory, primitive_set.system.r, ax, tails=0)
    ax.legend(fontsize=8, loc="lower left")
    return ax


def plot_trajectory(trajectory: Trajectory, radius: float, ax: Axes | None = None, tails: int = 8) -> Axes:
    """A recorded run: the robot's path, ``tails`` snapshots of the chain (dark to light in time) and the
    object's path to its final pose (a disc of ``radius`` m)."""
    ax = _axes(ax)
    _, robot, links, obj = trajectory.arrays()
    ax.plot(robot[:, 0], robot[:, 1], "-", color="0.6", lw=0.7, label="robot")
    for k in np.linspace(0, len(links) - 1, tails).astype(int) if tails else ():
        ax.plot(links[k][:, 0], links[k][:, 1], "-", color=plt.cm.viridis(k / len(links)), lw=1.5)
    ax.plot(obj[:, 0], obj[:, 1], "-", color="tab:red", lw=2, label="object")
    plot_object(obj[-1], radius, ax, color="tab:red")
    return ax


def _case(item: TrialResult | Summary, every: Sequence[TrialResult | Summary]) -> str:
    """A result's or summary's column label: its preference, with its object shape when ``every`` holds several."""
    return item.preference if len({x.shape for x in every}) == 1 else f"{item.shape}: {item.preference}"


def plot_trials(
    trials: Sequence[Trial], results: Sequence[TrialResult], primitive_set: PrimitiveSet, goal: ArrayLike
) -> plt.Figure:
    """Fig. 9 (or 12): one column a preference (and object shape, when several), one row a planner; the plan
    and the trials' final poses."""
    prefs = list(dict.fromkeys(_case(r, results) for r in results))
    planners = list(dict.fromkeys(r.planner for r in results))
    fig, axes = plt.subplots(len(planners), len(prefs), figsize=(4.2 * len(prefs), 3.8 * len(planners)), squeeze=False)
    for t, r in zip(trials, results, strict=True):
        ax = axes[planners.index(r.planner), prefs.index(_case(r, results))]
        if not ax.lines:
            plot_plan(t.plan, primitive_set, t.world, ax, goal=goal, robot_paths=False)
            ax.set_title(f"{_case(r, results)}, {r.planner}: {t.plan.counts}", fontsize=8)
            x0, y0 = np.min(t.plan.states[:, :2], axis=0) - 0.5
            x1, y1 = np.max(t.plan.states[:, :2], axis=0) + 0.5
            ax.set_xlim(min(x0, -1.6), max(x1, 1.6))
            ax.set_ylim(min(y0, -1.6), max(y1, 1.6))
        plot_object(r.final, primitive_set.system.r, ax, color="tab:red" if r.collided else "tab:blue", alpha=0.6)
    fig.tight_layout()
    return fig


def plot_summary(summaries: Sequence[Summary]) -> plt.Figure:
    """Fig. 11: (a) execution time (mean, sd) against the plans' prediction, (b) distance from the goal
    (mean, with min and max as error bars), one group of bars a preference (and object shape, when
    several), one bar a planner."""
    prefs = list(dict.fromkeys(_case(s, summaries) for s in summaries))
    planners = list(dict.fromkeys(s.planner for s in summaries))
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4))
    width = 0.8 / (len(planners) + 1)
    x = np.arange(len(prefs))
    colours = {"simple": "tab:green", "adjustable": "tab:red", "replanning": "tab:purple"}
    predicted = [next(s.predicted_time for s in summaries if _case(s, summaries) == p) for p in prefs]
    a.bar(x, predicted, width, color="tab:blue", label="model")
    for j, planner in enumerate(planners):
        rows = [next(s for s in summaries if _case(s, summaries) == p and s.planner == planner) for p in prefs]
        c = colours.get(planner, None)
        times = [s.time_mean for s in rows]
        a.bar(x + (j + 1) * width, times, width, yerr=[s.time_std for s in rows], color=c, label=planner)
        err = np.array([[s.mean_error - s.min_error, s.max_error - s.mean_error] for s in rows]).T
        b.bar(x + (j + 0.5) * width, [s.mean_error for s in rows], width, yerr=err, color=c, label=planner)
    for ax, label in ((a, "execution time (s)"), (b, "distance from goal (m)")):
        ax.set_xticks(x + 0.4 - width / 2, prefs)
        ax.set_ylabel(label)
        ax.legend(fontsize=8)
    a.set_title("(a) execution time, mean and sd")
    b.set_title("(b) error, mean, min and max")
    fig.tight_layout()
    return fig


def plot_snapshots(
    trajectory: Trajectory, radius: float, times: ArrayLike, axes: Sequence[Axes] | None = None, span: float = 0.6
) -> list[Axes]:
    """A strip of snapshots of a recorded run at ``times`` (s): robot, every chain joint and the object (a disc
    of ``radius`` m), each panel ``span`` m wide round the object; the title gives the chain's contact (its
    links within 1 cm of the object's surface)."""
    t, robot, links, obj = trajectory.arrays()
    times = np.atleast_1d(np.asarray(times, dtype=float))
    if axes is None:
        _, axes = plt.subplots(1, len(times), figsize=(3.2 * len(times), 3.4), sharex=True, sharey=True)
    axes = list(np.atleast_1d(axes))  # type: ignore[arg-type]
    for ax, when in zip(axes, times, strict=True):
        k = int(np.argmin(np.abs(t - when)))
        ax.plot(links[k][:, 0], links[k][:, 1], ".-", color="tab:purple", lw=1.2, ms=3)
        plot_robot(robot[k], ax)
        plot_object(obj[k], radius, ax, color="tab:blue")
        touching = int(np.sum(np.hypot(*(links[k][:, :2] - obj[k][:2]).T) < radius + 0.01))
        ax.set_title(f"t = {t[k]:.1f} s: {touching} links touch", fontsize=9)
        ax.set_xlim(obj[0][0] - span, obj[0][0] + span)
        ax.set_ylim(obj[0][1] - span, obj[0][1] + span)
        ax.set_aspect("equal")
    return axes
