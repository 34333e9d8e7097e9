"""Tree building of the particle RRT (Kim & Shell, Alg. 2 and 3), vectorized over batches of vertices.

One pass of the loop below is Alg. 2's lines 4-9 for a batch of samples at once:

* SAMPLE: an object state uniform in the free space, phi uniform in [0, 2*pi), a primitive, a rotation
  direction uniform over the allowed ones (and, for U0, a drag distance d). With ``proportions="equal"``
  (the default) the primitive's odds are its shortfall against an equal share of the tree over its recent
  success rate, so that U0, U1 and U2 hold equal shares of the vertices, as the paper's tree did ("the
  proportion of U0, U1 and U2 were equally distributed over 250,000 nodes", Sec. VI-C); drawn uniformly
  (``"sampled"``) U2, whose paths fail least, took 40 % of a 250,000-vertex tree and U1 28 %.
* NEAREST(X_rand, U(phi), tau): the vertex whose predicted successor under U(phi) lies nearest X_rand.
  The models translate the object by the same mean for any start, so this is an exact nearest-neighbour
  query at X_rand - mean (a grid of cells, `_NearestIndex`); poses are embedded as (x, y, w cos theta,
  w sin theta) with w = ``theta_weight`` m/rad. Alg. 2 gives NEAREST the sampled primitive, and the paper
  reads its plans by the primitives they use (Fig. 8's U0-only, U1-only, U1 + U2 and U2-only). So by
  default (``nearest="composition"``) every composition of primitives grows as an RRT of its own: with
  probability 1 - ``switch_probability`` NEAREST looks only among the vertices whose path used exactly one
  class of primitives that the sampled one keeps (U1 keeps U1-only, U0 + U1, U1 + U2 and U0 + U1 + U2), a
  class of k primitives chosen with odds k**-``class_power``; otherwise among the whole tree, which is how
  a class first gets vertices. The pure classes start at the root. ``"plain"`` is the whole tree always
  (NEAREST without the primitive), ``"affinity"`` the pure classes only. Measured on 250,000 x 64 trees
  with the paper's models (seeds 0-9; docs: decisions): a plain tree held no pure U0 or U1 path to the
  goal (0 of 1,175 goal vertices, seed 0), so Fig. 8's single-primitive plans could not be chosen; the
  affinity rule held pure paths but few mixes (a median of 50 U1/U2 mixes among about 1,400 goal plans),
  and the mix was chosen at alpha1 = 2e-4 in 1-2 of 10 seeds; the composition rule holds all four kinds
  (docs: results), k**-3 being the odds at which its selection seeds gave the most of Fig. 8's regimes.
* NEW_STATE: the predicted state X_near + mean, kept only if the object's disc stays free along its
  (straight) transition and the robot's u-, u, u+ keep ``robot_radius`` from walls and obstacles (checked
  at ``path_samples`` poses with half their spacing as margin, which bounds the path between them).
  More than half the candidates fail here, most at a point every such path passes through (the wrap or
  strike circle, the lead-in, the robot's stop): `PrimitiveSet.wall_clearance_bound` finds those before
  their paths are built. It is never below the path's true clearance, so exactly the same candidates fail.
* PROPAGATE (Alg. 3): every particle of X_near advances by a draw from the primitive's model. In
  ``simple`` mode every particle uses the edge's fixed phi, so the spread grows along a path; in
  ``adjustable`` mode phi is re-aimed from each particle's own pose at the predicted state (Alg. 2,
  line 7; Sec. VI-B).
* UPDATE_WEIGHT: every particle stands for a Gaussian kernel (the kernel-density reading of a particle
  set; bandwidth h = spread * P**(-1/6), Silverman's rule in 2-D, at least ``MIN_BANDWIDTH``). A particle
  keeps the share of its kernel whose object disc stays off walls and obstacles, 1 - Phi(-c / h) for a disc
  clearance c (the clearance is a distance field, so locally linear), and the weights are renormalized.
  The paper normalizes "based on the average of X_new.particles" without saying what the update is:
  dividing by the sum or by P times the average gives the same normalized weights, so the normalization is
  the paper's; the update itself (a weight lost to a collision) is tailkit's reading. In the open arena no
  particle comes near a wall often enough to matter (Fig. 8's plans are the same without it); with an
  obstacle it is what makes a particle that would hit the box count less at the next step.
  UPDATE_COST: the edge's execution time and its collision likelihood: the weight the object's particles
  lost, or the robot's path, shifted with the object by a particle's offset, reaching an obstacle
  (Phi((t - c) / h) for an offset t towards the obstacle at the path's tightest point, clearance c). A 0/1
  count would move in steps of 1/P; the kernels (`object_hit_probability`) resolve likelihoods far below
  that (a plan at 2 % and one at 0 % differ at P = 64). The accuracy term depends only on the stored
  particles, so the search computes it for the tolerance it is given.

Batches: NEAREST sees the tree as it stood at the start of its batch, and a batch adds at most
``batch_fraction`` of the tree, so the Voronoi bias of RRT is kept while numpy and the compiled loops of
`tailkit.planning.kernels` work on thousands of vertices at a time.

Random stream: SAMPLE's draws come first in each batch part's generator, PROPAGATE's model noise after, so
the tree's states, parents and edges do not depend on how the noise is drawn; the noise is float32 normals
(m, P, 3).
"""

from __future__ import annotations

import ctypes
import functools
import os
import sys
import threading
from collections.abc import Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import ndtr
from tqdm.auto import tqdm

from tailkit.angles import TWO_PI, wrap_to_pi
from tailkit.errors import PlanningError, TailkitError
from tailkit.motion_models import Primitive, frame_to_world
from tailkit.planning import kernels
from tailkit.planning.tree import Tree, check_tree_memory, inputs_digest
from tailkit.primitives import ROBOT_RADIUS, PrimitiveSet
from tailkit.pulley import U0_MIN_DISTANCE
from tailkit.validation import FloatArray, generator, integer_at_least
from tailkit.world import World

MODES = ("simple", "adjustable")
NEAREST_RULES = ("composition", "affinity", "plain")
PROPORTIONS = ("equal", "sampled")
#: Smallest kernel bandwidth (m) of a particle in the collision likelihood: the root's particles coincide.
MIN_BANDWIDTH = 1e-3
_MAX_EMPTY_BATCHES = 50
#: Points a cell of NEAREST's grid holds on average when laid out (measured: see _NearestIndex).
_PER_CELL = 16.0
#: The central differences of the clearance gradient: +x, -x, +y, -y by 1e-4 m, evaluated in one call.
_GRADIENT_STEPS = np.array([[1e-4, 0.0], [-1e-4, 0.0], [0.0, 1e-4], [0.0, -1e-4]])


@dataclass(frozen=True)
class PlannerConfig:
    """Settings of tree growth (SI units).

    Attributes:
        n_nodes: vertices of the tree, the root included (the paper: 250,000).
        n_particles: particles a vertex (P).
        mode: "simple" (fixed phi) or "adjustable" (phi re-aimed a particle).
        allowed: which primitives the tree may use.
        directions: which rotation directions it may use (+1 counterclockwise, -1 clockwise; the
            paper's experiments fix clockwise).
        u0_min_distance: smallest U0 drag distance d (m); the largest is (L - L_min) / 2.
        theta_weight: metres a radian of heading counts in NEAREST.
        robot_radius: radius of the disc the robot occupies (m), for its path's collision check.
        path_samples: poses a robot path is checked at; the check keeps half their spacing as a margin, so
            it holds for the whole continuous path.
        batch_fraction: largest batch as a fraction of the current tree.
        max_batch: largest batch (vertices).
        chunks: parts a batch is split into, computed in parallel threads (the result depends on this
            number, not on the machine's cores).
        nearest: "composition" (the default), "affinity" or "plain" (the module docstring).
        switch_probability: with "composition" or "affinity", the chance that NEAREST looks at the whole
            tree rather than at one class of vertices.
        class_power: with "composition", a class of k primitives is chosen with odds k**-class_power.
        proportions: "equal" (the primitives hold equal shares of the tree; the default) or "sampled"
            (SAMPLE draws the primitive uniformly).
    """

    n_nodes: int = 250_000
    n_particles: int = 64
    mode: str = "adjustable"
    allowed: tuple[Primitive, ...] = (Primitive.U0, Primitive.U1, Primitive.U2)
    directions: tuple[int, ...] = (1, -1)
    u0_min_distance: float = U0_MIN_DISTANCE
    theta_weight: float = 0.1
    robot_radius: float = ROBOT_RADIUS
    path_samples: int = 40
    batch_fraction: float = 0.125
    max_batch: int = 8192
    chunks: int = 2
    nearest: str = "composition"
    switch_probability: float = 0.3
    class_power: float = 3.0
    proportions: str = "equal"

    def __post_init__(self) -> None:
        for name, low in (("n_nodes", 2), ("n_particles", 1), ("path_samples", 2), ("max_batch", 1), ("chunks", 1)):
            integer_at_least(getattr(self, name), name, low)
        if self.mode not in MODES:
            raise TailkitError(f"mode must be one of {MODES}, got {self.mode!r}")
        if self.nearest not in NEAREST_RULES:
            raise TailkitError(f"nearest must be one of {NEAREST_RULES}, got {self.nearest!r}")
        if self.proportions not in PROPORTIONS:
            raise TailkitError(f"proportions must be one of {PROPORTIONS}, got {self.proportions!r}")
        prims = tuple(Primitive.parse(p) for p in self.allowed)
        if not prims or len(set(prims)) != len(prims):
            raise TailkitError(f"allowed must name at least one of U0, U1, U2, each once; got {self.allowed!r}")
        object.__setattr__(self, "allowed", prims)
        # Each exactly +1 or -1 (1.0 and numpy integers are fine; 1.9, True or "1" are not silently coerced).
        exact = all(not isinstance(d, (bool, np.bool_, str)) and d in (1, -1) for d in self.directions)
        dirs = tuple(int(d) for d in self.directions) if exact else ()
        if not dirs or len(set(dirs)) != len(dirs):
            raise TailkitError(f"directions must be (1,), (-1,) or (1, -1); got {self.directions!r}")
        object.__setattr__(self, "directions", dirs)
        for name in ("u0_min_distance", "theta_weight", "robot_radius"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0 or (name == "u0_min_distance" and v <= 0):
                raise TailkitError(f"{name} must be finite and >= 0 (u0_min_distance > 0), got {v!r}")
        if not (np.isfinite(self.class_power) and self.class_power >= 0):
            raise TailkitError(f"class_power must be finite and >= 0, got {self.class_power!r}")
        if not 0.0 <= self.switch_probability <= 1.0:
            raise TailkitError(f"switch_probability must lie in [0, 1], got {self.switch_probability!r}")
        if not 0.0 < self.batch_fraction <= 1.0:
            raise TailkitError(f"batch_fraction must lie in (0, 1], got {self.batch_fraction!r}")

    def to_dict(self) -> dict:
        """JSON-ready settings."""
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["allowed"] = [p.name for p in self.allowed]
        d["directions"] = list(self.directions)
        return d


def _embed(states: FloatArray, w: float) -> FloatArray:
    return np.column_stack([states[:, 0], states[:, 1], w * np.cos(states[:, 2]), w * np.sin(states[:, 2])])


class _NearestIndex:
    """Exact nearest vertex among a growing set: a uniform grid of cells over the arena's (x, y).

    A query searches rings of cells outward from its own (`kernels.grid_query`). The points are sorted by
    cell (`kernels.grid_layout`), with cells of about ``_PER_CELL`` points, whenever the set has grown by a
    quarter; points added in between are linked into per-cell lists. Ids and points live in arrays of fixed
    capacity.
    """

    def __init__(self, capacity: int, bounds: tuple[float, float, float, float]) -> None:
        self.ids = np.zeros(capacity, np.intp)
        self.points = np.zeros((capacity, 4))
        self.next = np.empty(capacity, np.intp)
        self.count = self.laid_out = 0
        self.bounds = bounds
        self.grid: tuple = ()

    def add(self, ids: NDArray[np.intp], points: FloatArray) -> None:
        k, begin = len(ids), self.count
        if k == 0:
            return
        self.ids[begin : begin + k] = ids
        self.points[begin : begin + k] = points
        self.count += k
        if self.count > 1.25 * self.laid_out:
            xmin, ymin, xmax, ymax = self.bounds
            h = float(np.sqrt((xmax - xmin) * (ymax - ymin) * _PER_CELL / self.count))
            nx, ny = int(np.ceil((xmax - xmin) / h)), int(np.ceil((ymax - ymin) / h))
            geometry = (xmin, ymin, h, nx, ny)
            head = np.full(nx * ny, -1, np.intp)
            self.grid = (
                *kernels.grid_layout(self.points, self.count, *geometry),
                head,
                self.next,
                self.points,
                *geometry,
            )
            self.laid_out = self.count
        else:
            kernels.grid_insert(self.grid[3], self.next, self.points, begin, self.count, *self.grid[6:])

    def __len__(self) -> int:
        return self.count

    def query(self, q: FloatArray) -> NDArray[np.intp]:
        """Vertex ids (m,) nearest to the query points (m, 4)."""
        return self.ids[kernels.grid_query(np.ascontiguousarray(q), self.grid)]


def check_pose_free(world: World, pose: ArrayLike, radius: float, name: str) -> FloatArray:
    """Validate a pose (3,) whose disc of ``radius`` (m) must lie free in the world."""
    q = np.asarray(pose, dtype=float)
    if q.shape != (3,) or not np.all(np.isfinite(q)):
        raise TailkitError(f"{name} must be a finite pose (x, y, theta), got {pose!r}")
    if not world.discs_free(q[:2], radius):
        xmin, ymin, xmax, ymax = world.bounds
        raise TailkitError(
            f"{name} {q[:2].tolist()} is outside the arena x in [{xmin}, {xmax}], y in [{ymin}, {ymax}] m "
            f"or within {radius} m of a wall or obstacle"
        )
    return q


def check_robot_clear(obj: FloatArray, robot: FloatArray, robot_radius: float) -> None:
    """Refuse a robot pose (3,) on the object (3,): the object's centre within the robot's disc."""
    gap = float(np.hypot(*(obj[:2] - robot[:2])))
    if gap < robot_radius:
        raise TailkitError(
            f"robot start {robot[:2].tolist()} lies on the object at {obj[:2].tolist()}: {gap:.3f} m apart, "
            f"closer than the robot's radius {robot_radius} m"
        )


class _Workspace:
    """Buffers one part of a batch reuses from batch to batch, up to ``size`` candidates.

    Fresh memory is expensive: every first touch of a 4 kB page faults (measured on the 2-core VM: writing a
    fresh 12.6 MB array took 17 ns a particle, rewriting it 2 ns), so the per-batch arrays are kept.
    """

    def __init__(self, size: int, n_particles: int, path_samples: int) -> None:
        self.particles = np.empty((size, n_particles, 3), np.float32)
        self.noise = np.empty((size, n_particles, 3), np.float32)
        self.weights = np.empty((size, n_particles), np.float32)
        self.collision = np.empty(size)
        self.good = np.empty(size, np.bool_)
        self.path_xy = np.empty((size, path_samples, 2))
        self.path_clearance = np.empty((size, path_samples))
        self.time, self.move_time, self.robot = np.empty(size), np.empty(size), np.empty((size, 3))
        self.clear, self.away = np.empty(size), np.empty((size, 2))


@dataclass
class _Batch:
    """Candidate edges of one batch (arrays over the candidates)."""

    target: FloatArray  # the samples X_rand (n, 3)
    near: NDArray[np.intp]
    parent: FloatArray  # predicted state of each candidate's parent (n, 3)
    prim: NDArray[np.int8]
    phi: FloatArray
    sign: FloatArray
    d: FloatArray
    local: FloatArray  # model-frame mean displacement (n, 3)
    new: FloatArray
    ok: NDArray[np.bool_]
    time: FloatArray
    move_time: FloatArray  # the part of time spent in u
    robot: FloatArray
    clear: FloatArray  # the robot path's clearance beyond robot_radius (m)
    away: FloatArray  # (n, 2) unit direction away from the nearest wall or obstacle at the tightest point
    # Filled by _propagate (views of its workspace; rows of valid candidates only):
    particles: NDArray[np.float32] | None = None
    weights: NDArray[np.float32] | None = None
    collision: FloatArray | None = None


def grow_tree(
    start: ArrayLike,
    world: World,
    primitive_set: PrimitiveSet,
    config: PlannerConfig | None = None,
    rng: np.random.Generator | None = None,
    robot_start: ArrayLike | None = None,
    progress: bool = True,
) -> Tree:
    """Grow a particle RRT from the object pose ``start`` (3,) (Alg. 2).

    Args:
        start: object start pose (m, m, rad), its disc free in ``world``.
        world: arena and obstacles.
        primitive_set: motion models and robot motions.
        config: growth settings (default `PlannerConfig()`, the paper's 250,000 vertices).
        rng: the random generator every draw goes through (default: seed 0).
        robot_start: the robot's pose (3,); default 0.6 m behind the object along its heading.
        progress: show a progress bar (tqdm).
    Returns:
        The tree, with ``config``, start and robot start in its metadata.
    """
    cfg = config or PlannerConfig()
    rng = generator(np.random.default_rng(0) if rng is None else rng)
    r = primitive_set.system.r
    q0 = check_pose_free(world, start, r, "start")
    if robot_start is None:
        robot_start = q0 - np.array([0.6 * np.cos(q0[2]), 0.6 * np.sin(q0[2]), 0.0])
    robot0 = check_pose_free(world, robot_start, cfg.robot_radius, "robot start")
    check_robot_clear(q0, robot0, cfg.robot_radius)
    check_tree_memory(cfg.n_nodes, cfg.n_particles)

    if Primitive.U0 in cfg.allowed and cfg.u0_min_distance >= primitive_set.system.max_drag_distance:
        raise TailkitError(
            f"u0_min_distance ({cfg.u0_min_distance} m) must be below U0's largest drag distance "
            f"(L - L_min)/2 = {primitive_set.system.max_drag_distance:.4f} m"
        )
    N, P = cfg.n_nodes, cfg.n_particles
    states, robots = np.empty((N, 3)), np.empty((N, 3))
    parents = np.full(N, -1, np.int32)
    prims = np.full(N, -1, np.int8)
    phis, dirs, dists = np.zeros(N), np.zeros(N, np.int8), np.zeros(N, np.float32)
    particles, weights = np.empty((N, P, 3), np.float32), np.empty((N, P), np.float32)
    e_time, e_move, e_coll = np.zeros(N), np.zeros(N), np.zeros(N)
    comp = np.zeros(N, np.int8)  # the set of primitives a vertex's path used, as bits 1 << p (root 0)
    states[0], robots[0] = q0, robot0
    particles[0], weights[0] = q0, 1.0 / P
    _madvise((states, robots, phis, e_time, e_move, e_coll, particles, weights), _MADV_NOHUGEPAGE)
    # The kernel maps the arrays' pages in the background (a fresh page costs several us to fault in).
    populating = threading.Thread(target=_madvise, args=((particles, weights), _MADV_POPULATE_WRITE), daemon=True)
    populating.start()

    # NEAREST's indexes: the whole tree, and one a class of vertices (`_classes`); the root is in the pure ones.
    index: dict = {key: _NearestIndex(N, world.bounds) for key in ("all", *_classes(cfg))}
    for key in index:
        if key == "all" or key in [1 << p for p in cfg.allowed]:
            index[key].add(np.zeros(1, np.intp), _embed(states[:1], cfg.theta_weight))

    workspaces = [_Workspace(cfg.max_batch, P, cfg.path_samples) for _ in range(cfg.chunks)]
    sqrt = np.stack([primitive_set.model(p).cov_sqrt for p in Primitive])  # once: U0's model is built per call

    # SAMPLE's odds of each allowed primitive. With proportions="equal": each primitive's shortfall against
    # an equal share of the tree after the next batch, over its success rate in the last batch, so that the
    # primitives hold equal shares of the vertices (Sec. VI-C: "equally distributed over 250,000 nodes").
    rate, count = np.ones(len(cfg.allowed)), np.zeros(len(cfg.allowed))
    odds: list[FloatArray | None] = [None]

    def candidates(size: int, chunk_rng: np.random.Generator, n: int, ws: _Workspace) -> _Batch:
        b = _extend(states[:n], robots[:n], index, world, primitive_set, cfg, chunk_rng, size, ws, odds[0])
        b.ok &= _propagate(b, particles, weights, world, primitive_set, cfg, chunk_rng, ws, sqrt)
        return b

    def store(b: _Batch, idx: NDArray[np.intp], start: int) -> None:
        sl = slice(start, start + len(idx))
        states[sl], robots[sl], parents[sl] = b.new[idx], b.robot[idx], b.near[idx]
        prims[sl], phis[sl], dirs[sl], dists[sl] = b.prim[idx], b.phi[idx], b.sign[idx], b.d[idx]
        np.take(b.particles, idx, axis=0, out=particles[sl])  # type: ignore[arg-type]  # no (k, P, 3) temporary
        np.take(b.weights, idx, axis=0, out=weights[sl])  # type: ignore[arg-type]
        e_time[sl], e_move[sl], e_coll[sl] = b.time[idx], b.move_time[idx], b.collision[idx]  # type: ignore[index]

    n = 1
    # A batch is split into `chunks` parts, each with its own child generator, computed by threads (numpy
    # and scipy release the GIL in their loops). The split, not the thread count, fixes the result.
    with (
        tqdm(total=N, initial=1, disable=not progress, unit="node", desc="growing tree") as bar,
        ThreadPoolExecutor(max_workers=min(cfg.chunks, os.cpu_count() or 1)) as pool,
    ):
        empty = 0
        while n < N:
            if empty >= _MAX_EMPTY_BATCHES:
                raise PlanningError(
                    f"the tree stopped growing at {n} vertices: {_MAX_EMPTY_BATCHES} batches in a row added none "
                    "(the arena may be too small or crowded for the robot's paths; check robot_radius and obstacles)"
                )
            n_before = n
            size = int(min(cfg.max_batch, max(16, np.ceil(cfg.batch_fraction * n))))
            parts = max(1, min(cfg.chunks, size // 512))
            sizes = [size // parts + (i < size % parts) for i in range(parts)]
            batches = list(pool.map(candidates, sizes, rng.spawn(parts), [n] * parts, workspaces))
            kept, starts = [], []
            for b in batches:
                kept.append(np.flatnonzero(b.ok)[: N - n])
                starts.append(n)
                n += len(kept[-1])
            if cfg.proportions == "equal":
                tried = sum(np.bincount(b.prim, minlength=3)[list(cfg.allowed)] for b in batches)
                added = sum(
                    np.bincount(b.prim[k], minlength=3)[list(cfg.allowed)] for b, k in zip(batches, kept, strict=True)
                )
                rate = np.where(tried > 0, (added + 1.0) / (tried + 1.0), rate)
                count += added
                nxt = min(cfg.max_batch, max(16.0, np.ceil(cfg.batch_fraction * n)))
                short = max((count.sum() + nxt * rate.mean()) / len(count), count.max()) - count
                short = np.maximum(short, 1e-3 * nxt)
                odds[0] = (short / rate) / (short / rate).sum()
            for b, k, start in zip(batches, kept, starts, strict=True):
                comp[start : start + len(k)] = comp[b.near[k]] | (np.int8(1) << b.prim[k])  # parents: older
            points = _embed(np.concatenate([b.new[k] for b, k in zip(batches, kept, strict=True)]), cfg.theta_weight)
            # The parts' stores and the indexes' additions touch disjoint arrays: the two threads share them
            # (the largest first), rather than one thread adding to the indexes while the other waits.
            jobs = _index_jobs(index, np.arange(n_before, n), points, _labels(cfg, comp[n_before:n]))
            jobs[1:1] = [functools.partial(store, *job) for job in zip(batches, kept, starts, strict=True)]
            for future in [pool.submit(job) for job in jobs]:
                future.result()
            bar.update(n - n_before)
            empty = empty + 1 if n == n_before else 0
    populating.join()
    meta = {
        "config": cfg.to_dict(),
        "start": q0.tolist(),
        "robot_start": robot0.tolist(),
        "world": {"width": world.width, "height": world.height, "obstacles": len(world.obstacles)},
        "inputs": inputs_digest(primitive_set, world),
        # Each primitive's one-step covariance (SI, model frame): J2's per-transition reading needs it.
        "transition_covariances": {p.name: primitive_set.model(p).cov.tolist() for p in Primitive},
    }
    return Tree(states, robots, parents, prims, phis, dirs, dists, particles, weights, e_time, e_move, e_coll, meta)


_MADV_NOHUGEPAGE = 15
_MADV_POPULATE_WRITE = 23  # Linux 5.14+: fault pages in, writable, without changing their contents


def _madvise(arrays: Iterable[NDArray], *advice: int) -> None:
    """Give Linux each ``advice`` in turn for the whole pages inside each array; elsewhere, or where the kernel
    does not know it, nothing happens. Safe while other threads use the arrays: no advice here changes their
    contents.

    The tree's arrays get 4 kB pages, not the 2 MB pages numpy asks for: on the 2-core VM, faulting 192 MB
    in took 0.40-0.51 s of CPU in 2 MB pages and 0.05-0.06 s in 4 kB pages, on cores the growth's workers
    need; they read a vertex's rows (768 B of particles at P = 64) one at a time, where large pages save
    little. Particles and weights are also faulted in ahead, in a thread of
    their own (`_MADV_POPULATE_WRITE`), so that storing a batch does not wait for its pages."""
    if not sys.platform.startswith("linux"):
        return
    try:
        madvise = ctypes.CDLL(None, use_errno=True).madvise
    except (OSError, AttributeError):
        return
    madvise.argtypes, madvise.restype = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int], ctypes.c_int
    page = os.sysconf("SC_PAGE_SIZE")
    for a in arrays:
        start = -(-a.ctypes.data // page) * page  # whole pages inside the array only
        end = (a.ctypes.data + a.nbytes) // page * page
        if end > start:
            for what in advice:
                madvise(start, end - start, what)


def _classes(cfg: PlannerConfig) -> list[int]:
    """The classes of vertices NEAREST may look among, as sets of primitives (bits 1 << p): none for "plain";
    one a primitive for "affinity"; every composition of the allowed primitives for "composition"."""
    if cfg.nearest == "plain":
        return []
    bits = [1 << p for p in cfg.allowed]
    if cfg.nearest == "affinity":
        return bits
    full = sum(bits)
    return [c for c in range(1, full + 1) if c & full == c]


@functools.cache
def _class_odds(cfg: PlannerConfig) -> list[tuple[int, NDArray[np.int8], FloatArray]]:
    """With "composition": for each allowed primitive, the classes that keep it and NEAREST's odds of each.

    A class of k primitives is kept by k of them; odds k**-class_power favour the pure ones."""
    out = []
    for p in cfg.allowed:
        keep = np.array([c for c in _classes(cfg) if c >> p & 1], np.int8)
        odds = np.array([bin(c).count("1") for c in keep], float) ** -cfg.class_power
        out.append((int(p), keep, odds / odds.sum()))
    return out


def _labels(cfg: PlannerConfig, comp: NDArray[np.int8]) -> NDArray[np.int8]:
    """Each vertex's class (`_classes`): its path's primitive if pure ("affinity"; 0 when mixed) or its
    path's composition ("composition")."""
    if cfg.nearest == "affinity":
        return np.where((comp & (comp - 1)) == 0, comp, 0).astype(np.int8)
    return comp


def _index_jobs(
    index: dict, ids: NDArray[np.intp], points: FloatArray, labels: NDArray[np.int8]
) -> list[functools.partial]:
    """The additions of new vertices ``ids`` (embedded as ``points``, of classes ``labels``) to NEAREST's
    indexes, one callable an index, the whole tree's first."""
    jobs = [functools.partial(index["all"].add, ids, points)]
    for key, idx in index.items():
        if key != "all":
            m = labels == key
            jobs.append(functools.partial(idx.add, ids[m], points[m]))
    return jobs


def _extend(
    states: FloatArray,
    robots: FloatArray,
    index: dict,
    world: World,
    primitive_set: PrimitiveSet,
    cfg: PlannerConfig,
    rng: np.random.Generator,
    size: int,
    ws: _Workspace | None = None,
    odds: FloatArray | None = None,
) -> _Batch:
    """SAMPLE, NEAREST and NEW_STATE for a batch of ``size`` candidates (``ws``: buffers to reuse; ``odds``:
    SAMPLE's probability of each allowed primitive, default uniform)."""
    ws = ws or _Workspace(size, 1, cfg.path_samples)
    r = primitive_set.system.r
    hw, hh = 0.5 * world.width, 0.5 * world.height
    target = np.column_stack([world.sample_free(size, rng, clearance=r), rng.uniform(-np.pi, np.pi, size)])
    prim = rng.choice(np.array([int(p) for p in cfg.allowed], np.int8), size, p=odds)
    sign = rng.choice(np.array(cfg.directions, float), size)
    phi = rng.uniform(0.0, TWO_PI, size)
    d_max = primitive_set.system.max_drag_distance
    d = np.where(prim == Primitive.U0, rng.uniform(cfg.u0_min_distance, d_max, size), 0.0)
    # The tree stores d as float32: plan with the value it keeps (never rounded above the largest d).
    d = np.minimum(d.astype(np.float32).astype(float), d_max)
    local = primitive_set.local_means(prim, d)
    delta = frame_to_world(local, phi, sign)
    query = _embed(target - delta, cfg.theta_weight)
    near = np.empty(size, np.intp)
    whole = np.ones(size, np.bool_)  # the samples that look among the whole tree
    if cfg.nearest != "plain":
        # Most samples extend a vertex of a class that the sampled primitive keeps (`_classes`).
        stay = rng.random(size) >= cfg.switch_probability
        cls = (np.int8(1) << prim).astype(np.int8)
        if cfg.nearest == "composition":
            for p, keep, odds_c in _class_odds(cfg):
                m = np.flatnonzero(prim == p)
                cls[m] = rng.choice(keep, m.size, p=odds_c)
        for c in np.unique(cls[stay]):
            if len(index[int(c)]):
                m = np.flatnonzero(stay & (cls == c))
                near[m] = index[int(c)].query(query[m])
                whole[m] = False
    m = np.flatnonzero(whole)
    near[m] = index["all"].query(query[m])
    parent = states[near]
    new = parent + delta
    new[:, 2] = wrap_to_pi(new[:, 2])
    ok = world.discs_free(new[:, :2], r) & world.segments_free(parent[:, :2], new[:, :2], clearance=r)
    time, move_time, robot = ws.time[:size], ws.move_time[:size], ws.robot[:size]
    clear, away = ws.clear[:size], ws.away[:size]
    time.fill(0.0), move_time.fill(0.0), robot.fill(0.0), clear.fill(-np.inf), away.fill(0.0)  # type: ignore[func-returns-value]
    for p in cfg.allowed:
        m = np.flatnonzero((prim == p) & ok)
        # Most rejected candidates' paths cross a wall at a point every such path passes through: skip
        # building those (the bound is exact at those points, and the check below is no looser there).
        if m.size:
            bound = primitive_set.wall_clearance_bound(p, parent[m], phi[m], sign[m], d[m], new[m], (hw, hh))
            m = m[bound >= cfg.robot_radius - 1e-9]
        if m.size == 0:
            continue
        batch, parts = primitive_set.path_batch(p, parent[m], robots[near[m]], phi[m], sign[m], d[m], new[m])
        xy, c = ws.path_xy[: len(m)], ws.path_clearance[: len(m)]
        # Clearance is 1-Lipschitz along the path, so the bound between samples holds for the continuous path.
        spacing = batch.total_lengths / (cfg.path_samples - 1)
        low, k = kernels.path_clearances(
            batch.segment_poses,
            batch.cumulative_lengths,
            batch.turns,
            batch.lengths,
            batch.radii,
            hw,
            hh,
            spacing,
            -np.inf if world.obstacles else cfg.robot_radius,  # a path nearer a wall is rejected
            xy,
            c,
        )
        if world.obstacles:
            np.minimum(c, world.clearance(xy.reshape(-1, 2)).reshape(c.shape), out=c)
            low, k = kernels.tightest(c, spacing)
        clear[m] = low - cfg.robot_radius
        # Which way is free at the tightest point: the clearance gradient, by finite differences.
        tight = xy[np.arange(len(m)), k]
        probes = world.clearance((tight + _GRADIENT_STEPS[:, None]).reshape(-1, 2)).reshape(4, len(m))
        grad = np.column_stack([probes[0] - probes[1], probes[2] - probes[3]])
        away[m] = grad / np.maximum(np.linalg.norm(grad, axis=1, keepdims=True), 1e-12)
        time[m] = batch.total_lengths / primitive_set.speed(p)
        move_time[m] = np.abs(batch.lengths[:, parts[1]]).sum(axis=1) / primitive_set.speed(p)
        robot[m] = batch.ends
    ok &= clear >= 0.0
    return _Batch(target, near, parent, prim, phi, sign, d, local, new, ok, time, move_time, robot, clear, away)


def kernel_bandwidth(xy: FloatArray, weights: FloatArray) -> FloatArray:
    """Kernel bandwidth (m), (m,), of particle sets xy (m, P, 2) with weights (m, P): Silverman's rule in 2-D.

    h = sigma * P**(-1/6) for a per-axis standard deviation sigma, at least ``MIN_BANDWIDTH``.
    """
    wsum = weights.sum(axis=1)
    mean = (weights[..., None] * xy).sum(axis=1) / wsum[:, None]
    var = (weights * ((xy - mean[:, None]) ** 2).sum(axis=-1)).sum(axis=1) / wsum
    return np.maximum(np.sqrt(0.5 * var) * xy.shape[1] ** (-1.0 / 6.0), MIN_BANDWIDTH)


def object_hit_probability(world: World, xy: FloatArray, weights: FloatArray, radius: float) -> FloatArray:
    """Share of each particle's Gaussian kernel whose object disc overlaps a wall or obstacle, (m, P).

    Args:
        world: arena and obstacles.
        xy: particle positions (m, P, 2) (m).
        weights: their weights (m, P), for the bandwidth (`kernel_bandwidth`).
        radius: the object's radius (m).
    Returns:
        Phi(-c / h) for each particle's disc clearance c (m) and its set's bandwidth h.
    """
    c = world.clearance(xy.reshape(-1, 2)).reshape(xy.shape[:-1]) - radius
    return ndtr(-c / kernel_bandwidth(xy, weights)[:, None])


def _propagate(
    b: _Batch,
    particles: NDArray[np.float32],
    weights: NDArray[np.float32],
    world: World,
    primitive_set: PrimitiveSet,
    cfg: PlannerConfig,
    rng: np.random.Generator,
    ws: _Workspace,
    sqrt: FloatArray,
) -> NDArray[np.bool_]:
    """PROPAGATE, UPDATE_WEIGHT and UPDATE_COST (Alg. 3) for the valid candidates; returns who survived.

    ``sqrt`` (3, 3, 3): a factor S (S S^T = cov) of each primitive's model covariance, by primitive index.

    Compiled (`tailkit.planning.kernels`): the formulas of `kernel_bandwidth` and `object_hit_probability`
    particle by particle, on the particles as the tree stores them (float32). The model noise is drawn as
    float32 standard normals (m, P, 3), candidate by candidate: faster to draw than float64, and finer than
    the float32 the particles are kept in.
    """
    n, P = len(b.near), particles.shape[1]
    b.particles, b.weights, b.collision = ws.particles[:n], ws.weights[:n], ws.collision[:n]
    rows = np.flatnonzero(b.ok)
    if rows.size == 0:
        return b.ok
    z = rng.standard_normal(dtype=np.float32, out=ws.noise[: rows.size])
    adjustable = cfg.mode == "adjustable"
    kernels.move_particles(
        particles, b.near, rows, b.local, sqrt, b.prim, b.phi, b.sign, b.new, adjustable, z, ws.particles
    )
    # The walls' clearance is computed in the kernel; obstacles' through the world.
    extra = np.zeros((0, 0))
    if world.obstacles:
        extra = world.clearance(ws.particles[rows, :, :2].reshape(-1, 2).astype(float)).reshape(rows.size, P)
    hw, hh = 0.5 * world.width, 0.5 * world.height
    kernels.weigh_particles(
        particles,
        weights,
        b.near,
        rows,
        ws.particles,
        primitive_set.system.r,
        hw,
        hh,
        extra,
        b.parent,
        b.away,
        b.clear,
        MIN_BANDWIDTH,
        ws.weights,
        ws.collision,
        ws.good,
    )
    out = b.ok.copy()
    out[rows] = ws.good[rows]
    return out
