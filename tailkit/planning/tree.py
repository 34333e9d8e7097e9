"""The particle RRT as arrays (Kim & Shell, Sec. V): one row a vertex, no Python object per node.

Vertex i holds the predicted object state, the robot state, P weighted particles of the object pose and
the label of the edge that reaches it from ``parents[i]`` (primitive, phi, rotation direction, U0 drag
distance) together with that edge's objective terms. The root is vertex 0 and every parent index is
smaller than its child's, so insertion order is a topological order.

Trees are saved as ``.npz`` archives of plain arrays plus a JSON string of metadata (no pickle).
"""

from __future__ import annotations

import json
import os
import zipfile
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from tailkit.command import Command
from tailkit.errors import TailkitError
from tailkit.motion_models import Primitive

TREE_FORMAT = "tailkit.tree/2"


def accumulate(parents: NDArray[np.integer], values: NDArray) -> NDArray:
    """Sum of ``values`` over every vertex's path from the root, the root's own value included.

    Pointer doubling: after pass k every vertex holds the sum over its 2**k nearest ancestors, so a tree of
    depth D takes log2(D) vectorized passes. This is what Dijkstra's algorithm computes on a tree, where
    each vertex has exactly one incoming edge.
    """
    acc = np.array(values, copy=True)
    anc = np.array(parents, dtype=np.int64, copy=True)
    while True:
        up = anc >= 0
        if not up.any():
            return acc
        a = np.where(up, anc, 0)
        acc = np.where(up, acc + acc[a], acc)
        anc = np.where(up, anc[a], -1)


@dataclass(eq=False)
class Tree:
    """Arrays of a grown tree with n vertices and P particles a vertex.

    Attributes:
        states: (n, 3) predicted object poses (m, m, rad).
        robots: (n, 3) robot poses once the edge's primitive is complete.
        parents: (n,) parent vertex, -1 for the root.
        kinds: (n,) primitive index of the incoming edge (0, 1, 2), -1 for the root.
        phis: (n,) drag direction of the incoming edge (rad).
        directions: (n,) rotation direction of the incoming edge (+1, -1), 0 for the root.
        distances: (n,) U0 drag distance d of the incoming edge (m), 0 for U1 and U2.
        particles: (n, P, 3) particles of the object pose (float32).
        weights: (n, P) particle weights, each row summing to 1 (float32).
        edge_time: (n,) execution time of the incoming edge's u-, u, u+ (s); J1's term.
        edge_collision: (n,) likelihood that the edge's object or robot motion hits an obstacle; J3's term.
        meta: free metadata (configuration, seed, scenario), stored as JSON.
    """

    states: NDArray[np.float64]
    robots: NDArray[np.float64]
    parents: NDArray[np.int32]
    kinds: NDArray[np.int8]
    phis: NDArray[np.float64]
    directions: NDArray[np.int8]
    distances: NDArray[np.float32]
    particles: NDArray[np.float32]
    weights: NDArray[np.float32]
    edge_time: NDArray[np.float64]
    edge_collision: NDArray[np.float64]
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.states)

    @property
    def n_particles(self) -> int:
        """Particles a vertex."""
        return self.particles.shape[1]

    def command(self, node: int) -> Command:
        """The command of the edge into ``node`` (not the root), as the tree's arrays hold it."""
        if not 0 < node < len(self):
            raise TailkitError(f"node must be a non-root vertex index in [1, {len(self)}), got {node}")
        p = Primitive(int(self.kinds[node]))
        d = float(self.distances[node]) if p is Primitive.U0 else None
        return Command(p, float(self.phis[node]), int(self.directions[node]), d)

    def path_to(self, node: int) -> NDArray[np.intp]:
        """Vertex indices from the root to ``node`` (inclusive)."""
        if not 0 <= node < len(self):
            raise TailkitError(f"node must be a vertex index in [0, {len(self)}), got {node}")
        out = [node]
        while self.parents[out[-1]] >= 0:
            out.append(int(self.parents[out[-1]]))
        return np.array(out[::-1], dtype=np.intp)

    def depths(self) -> NDArray[np.int64]:
        """Edges from the root to every vertex, shape (n,)."""
        return accumulate(self.parents, (self.parents >= 0).astype(np.int64))

    def nbytes(self) -> int:
        """Memory held by the arrays (bytes)."""
        return sum(getattr(self, f.name).nbytes for f in fields(self) if f.name != "meta")

    def save(self, path: str | os.PathLike) -> Path:
        """Write the tree to an ``.npz`` file (uncompressed, no pickle); returns the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "meta"}
        meta = json.dumps({"format": TREE_FORMAT, **self.meta})
        with open(path, "wb") as fh:
            np.savez(fh, meta=np.array(meta), **arrays)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> Tree:
        """Read a tree written by `save`."""
        try:
            # np.load leaks its file handle when the zip is broken: own the handle.
            with open(Path(path), "rb") as fh, np.load(fh, allow_pickle=False) as data:
                meta = json.loads(str(data["meta"]))
                if meta.pop("format", None) != TREE_FORMAT:
                    raise TailkitError(f"{path} is not a tailkit tree (format {TREE_FORMAT})")
                arrays = {f.name: data[f.name] for f in fields(cls) if f.name != "meta"}
        except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            if isinstance(exc, TailkitError):
                raise
            raise TailkitError(f"cannot read tree {path}: {exc}") from exc
        return cls(meta=meta, **arrays)
