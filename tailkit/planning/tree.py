"""The particle RRT as arrays (Kim & Shell, Sec. V): one row a vertex, no Python object per node.

Vertex i holds the predicted object state, the robot state, P weighted particles of the object pose and
the label of the edge that reaches it from ``parents[i]`` (primitive, phi, rotation direction, U0 drag
distance) together with that edge's objective terms. The root is vertex 0 and every parent index is
smaller than its child's, so insertion order is a topological order.

Trees are saved as ``.npz`` archives of plain arrays plus a JSON string of metadata (no pickle), atomically;
`Tree.load` validates a file completely before anything uses it (a corrupt or hostile file could
otherwise make the search loop forever or allocate terabytes).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path

import numba
import numpy as np
from numpy.typing import NDArray

from tailkit.angles import wrap_to_pi
from tailkit.command import Command
from tailkit.errors import TailkitError
from tailkit.motion_models import Primitive, frame_to_world
from tailkit.primitives import PrimitiveSet
from tailkit.storage import atomic_write, check_regular, json_number, open_regular, parse_json
from tailkit.world import World

TREE_FORMAT = "tailkit.tree/3"


@numba.njit(cache=True, nogil=True)
def _accumulate(parents, values, acc):  # pragma: no cover - compiled
    """acc[i] = values[i] + acc[parents[i]] in index order; False if some parent does not precede its child."""
    for i in range(parents.shape[0]):
        p = parents[i]
        if p >= i:
            return False
        acc[i] = values[i] + (acc[p] if p >= 0 else 0)
    return True


def accumulate(parents: NDArray[np.integer], values: NDArray) -> NDArray:
    """Sum of ``values`` over every vertex's path from the root, the root's own value included.

    Parents precede their children (every tree's insertion order), so one pass in index order adds each
    vertex's value to its parent's finished sum: what Dijkstra's algorithm computes on a tree, where each
    vertex has exactly one incoming edge.
    """
    v = np.asarray(values)
    acc = np.empty_like(v)
    if not _accumulate(np.asarray(parents), v, acc):
        raise TailkitError("accumulate needs every parent index below its child's (or -1 for a root)")
    return acc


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
        edge_time: (n,) execution time of the incoming edge's u-, u, u+ (s).
        edge_move_time: (n,) the part of it spent in u, the primitive's own motion (s); J1's term
            (`tailkit.planning.search`).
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
    edge_move_time: NDArray[np.float64]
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

    @classmethod
    def array_names(cls) -> tuple[str, ...]:
        """Names of the array attributes, in file order."""
        return tuple(f.name for f in fields(cls) if f.name != "meta")

    def save(self, path: str | os.PathLike) -> Path:
        """Write the tree to an ``.npz`` file (uncompressed, no pickle) atomically; returns the path.

        The archive goes to a temporary file that replaces ``path`` only once complete
        (`tailkit.storage.atomic_write`), so a full disk or a crash leaves any previous file intact.
        """
        arrays = {name: getattr(self, name) for name in self.array_names()}
        meta = json.dumps({"format": TREE_FORMAT, **self.meta})
        return atomic_write(path, lambda fh: np.savez(fh, meta=np.array(meta), **arrays))

    @classmethod
    def read_meta(cls, path: str | os.PathLike) -> dict:
        """The metadata of a tree file (without its format key), read without loading the arrays."""
        with _open_tree(path) as (zf, headers):
            return _read_meta(zf, headers, path)

    @classmethod
    def load(
        cls, path: str | os.PathLike, world: World | None = None, primitive_set: PrimitiveSet | None = None
    ) -> Tree:
        """Read a tree written by `save`, validated before use (TailkitError naming what is wrong).

        Checked before anything is allocated: every array is there with the dtype kind and the shape of
        an n-vertex, P-particle tree, and its size agrees with the bytes the file holds (a header that
        claims more is refused, not allocated). Checked on the values: parents[0] = -1 and
        0 <= parents[i] < i (so the parent links are a tree: no cycle, no dangling index), primitive
        codes in {0, 1, 2} and directions in {+1, -1} (the root's -1 and 0), every float finite, edge
        times and U0 distances >= 0, collision likelihoods in [0, 1], weights >= 0 summing to 1 a vertex,
        every path's time finite; integers are range-checked before they are cast to their dtype. With
        ``world`` and ``primitive_set``, the tree must also fit them (`check_tree_fits`).
        """
        with _open_tree(path) as (zf, headers):
            meta = _read_meta(zf, headers, path)
            _check_headers(headers, path)
            try:
                arrays = {name: _read_array(zf, name) for name in cls.array_names()}
            except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
                raise TailkitError(f"cannot read tree {path}: {exc}") from exc
        arrays = _cast(arrays, path)
        _check_values(arrays, path)
        tree = cls(meta=meta, **arrays)
        if world is not None and primitive_set is not None:
            check_tree_fits(tree, world, primitive_set, path)
        return tree


#: The dtype each array is kept in, and the shape of each as (vertices, particles, ...) placeholders.
_DTYPES = {
    "states": np.float64,
    "robots": np.float64,
    "parents": np.int32,
    "kinds": np.int8,
    "phis": np.float64,
    "directions": np.int8,
    "distances": np.float32,
    "particles": np.float32,
    "weights": np.float32,
    "edge_time": np.float64,
    "edge_move_time": np.float64,
    "edge_collision": np.float64,
}
_SHAPES = {
    "states": ("n", 3),
    "robots": ("n", 3),
    "particles": ("n", "P", 3),
    "weights": ("n", "P"),
}


def tree_nbytes(n_nodes: int, n_particles: int) -> int:
    """Bytes the arrays of a tree with ``n_nodes`` vertices and ``n_particles`` particles a vertex hold."""
    per_vertex = 0
    for name, dtype in _DTYPES.items():
        shape = _SHAPES.get(name, ("n",))
        size = math.prod(int(n_particles) if s == "P" else int(s) for s in shape[1:])  # exact for any count
        per_vertex += size * np.dtype(dtype).itemsize
    return int(n_nodes) * per_vertex


def physical_memory() -> int | None:
    """Bytes of physical memory of this machine, or None where the platform does not say."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):
        return None


def check_tree_memory(n_nodes: int, n_particles: int) -> int:
    """Raise TailkitError if a tree of this size could not fit in this machine's memory; returns its bytes."""
    need, have = tree_nbytes(n_nodes, n_particles), physical_memory()
    if have is not None and need > have:
        raise TailkitError(
            f"a tree of {n_nodes} vertices with {n_particles} particles needs at least {need / 1e9:.3g} GB of "
            f"memory; this machine has {have / 1e9:.3g} GB: use fewer vertices or particles"
        )
    return need


@contextmanager
def _open_tree(path: str | os.PathLike) -> Iterator[tuple[zipfile.ZipFile, dict]]:
    """The tree archive and every member's npy header (shape, dtype), checked against the file's bytes."""
    path = Path(path)
    fh = open_regular(path, "tree")  # a FIFO would block forever, a folder cannot be read
    try:
        size = check_regular(fh, path, "tree")
        zf = zipfile.ZipFile(fh)
    except (OSError, zipfile.BadZipFile, ValueError) as exc:
        fh.close()
        raise TailkitError(f"cannot read tree {path}: {exc}") from exc
    with fh, zf:
        try:
            headers = _headers(zf, path, size)
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            if isinstance(exc, TailkitError):
                raise
            raise TailkitError(f"cannot read tree {path}: {exc}") from exc
        yield zf, headers


def _headers(zf: zipfile.ZipFile, path: Path, size: int) -> dict:
    headers, stored = {}, 0
    for info in zf.infolist():
        name = info.filename.removesuffix(".npy")
        if info.compress_type != zipfile.ZIP_STORED:
            raise TailkitError(f"cannot read tree {path}: {info.filename} is compressed; tailkit trees are not")
        if info.file_size != info.compress_size:  # a stored member's two sizes agree unless the index lies
            raise TailkitError(
                f"cannot read tree {path}: its index gives {info.filename} {info.file_size} bytes but stores "
                f"{info.compress_size}"
            )
        stored += info.compress_size
        with zf.open(info) as fh:
            version = np.lib.format.read_magic(fh)
            read_header = (
                np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
            )
            shape, _, dtype = read_header(fh)
            data = info.file_size - fh.tell()
        if dtype.hasobject:
            raise TailkitError(f"cannot read tree {path}: {info.filename} holds Python objects")
        claimed = int(np.prod(shape, dtype=object)) * dtype.itemsize
        if claimed != data:
            raise TailkitError(
                f"cannot read tree {path}: {name} claims {claimed} bytes (shape {shape}, {dtype}) but the file "
                f"holds {data} bytes for it"
            )
        headers[name] = (shape, dtype)
    if stored > size:
        raise TailkitError(f"cannot read tree {path}: its members claim {stored} bytes; the file has {size}")
    return headers


def _read_array(zf: zipfile.ZipFile, name: str) -> NDArray:
    with zf.open(f"{name}.npy") as fh:
        return np.lib.format.read_array(fh, allow_pickle=False)


def _read_meta(zf: zipfile.ZipFile, headers: dict, path: str | os.PathLike) -> dict:
    if "meta" not in headers or headers["meta"][0] != () or headers["meta"][1].kind != "U":
        raise TailkitError(f"{path} is not a tailkit tree (format {TREE_FORMAT}): no metadata string")
    try:
        text = str(_read_array(zf, "meta"))
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise TailkitError(f"cannot read tree {path}: its metadata cannot be read ({exc})") from exc
    meta = parse_json(text, f"tree {path}'s metadata")
    if not isinstance(meta, dict):
        raise TailkitError(f"{path}: tree metadata must be a JSON object, got a {type(meta).__name__}")
    if meta.pop("format", None) != TREE_FORMAT:
        raise TailkitError(f"{path} is not a tailkit tree (format {TREE_FORMAT})")
    _check_meta_types(meta, path)
    return meta


#: The JSON type of the metadata fields a tree is matched by (the start's values are numbers; the settings
#: are compared with the wanted ones as JSON text, so a string or a bool there never matches a number).
_META_TYPES = {"seed": int, "scenario": str, "inputs": str, "start": list, "config": dict}


def _check_meta_types(meta: dict, path: str | os.PathLike) -> None:
    """Strict JSON types of the metadata a tree is matched by: no string or bool where a number belongs."""
    for key, kind in _META_TYPES.items():
        if key in meta and (not isinstance(meta[key], kind) or isinstance(meta[key], bool)):
            raise TailkitError(f"{path}: tree metadata {key!r} must be a JSON {kind.__name__}, got {meta[key]!r:.60}")
    if "start" in meta:
        if len(meta["start"]) != 3:
            raise TailkitError(f"{path}: tree metadata 'start' must be a pose (x, y, theta), got {meta['start']!r:.60}")
        for v in meta["start"]:
            json_number(v, f"{path}: tree metadata 'start'")


def _cast(arrays: dict, path: str | os.PathLike) -> dict:
    """Every array in its dtype (`_DTYPES`); an integer array's values are range-checked before the cast,
    so a code such as 257 is refused instead of wrapping round to 1."""
    out = {}
    for name, a in arrays.items():
        want = np.dtype(_DTYPES[name])
        if want.kind == "i" and a.size:
            info = np.iinfo(want)  # type: ignore[type-var]
            low, high = a.min(), a.max()
            if low < info.min or high > info.max:
                raise TailkitError(
                    f"{path}: corrupt tree: {name} holds {low if low < info.min else high}, outside its type "
                    f"{want} ([{info.min}, {info.max}])"
                )
        out[name] = a.astype(want, copy=False)
    return out


#: How far (m, rad) an edge's step may differ from its models' mean step (a float32 drag distance's rounding).
FIT_TOLERANCE = 1e-4


def check_tree_fits(
    tree: Tree, world: World, primitive_set: PrimitiveSet, path: str | os.PathLike = "the tree"
) -> None:
    """Check by content that ``tree`` was grown in ``world`` with ``primitive_set``'s models (TailkitError if not).

    Every vertex's object state must be free in the world (inside the arena, off the obstacles) and every
    edge's straight object transition free, as growing checks them; and every edge must move the object by
    its primitive's mean pose change (the models' mean for its phi, direction and U0 distance), which is
    how the tree predicts it. A copied settings digest cannot pass this.
    """
    r = primitive_set.system.r
    bad = np.asarray(~world.discs_free(tree.states[:, :2], r), dtype=bool)
    child = np.arange(1, len(tree))
    parent = tree.parents[1:]
    bad[1:] |= ~world.segments_free(tree.states[parent, :2], tree.states[child, :2], clearance=r)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise TailkitError(
            f"{path} does not fit this world: vertex {k} at {tree.states[k, :2].round(3).tolist()} m is outside "
            f"the arena or in an obstacle, or reached through one ({int(bad.sum())} vertices in all)"
        )
    if not len(child):
        return
    local = primitive_set.local_means(tree.kinds[1:], tree.distances[1:].astype(np.float64))
    step = tree.states[child] - tree.states[parent] - frame_to_world(local, tree.phis[1:], tree.directions[1:])
    step[:, 2] = wrap_to_pi(step[:, 2])
    off = np.abs(step).max(axis=1) > FIT_TOLERANCE
    if off.any():
        k = int(np.flatnonzero(off)[0]) + 1
        raise TailkitError(
            f"{path} was not grown with these motion models: vertex {k}'s edge moves the object by "
            f"{(tree.states[k] - tree.states[tree.parents[k]]).round(4).tolist()}, the models predict another "
            f"step ({int(off.sum())} edges in all)"
        )


def _check_headers(headers: dict, path: str | os.PathLike) -> None:
    """Every array present, of its dtype kind, with the shapes of one n-vertex, P-particle tree."""
    missing = [name for name in _DTYPES if name not in headers]
    if missing:
        raise TailkitError(f"cannot read tree {path}: arrays {missing} missing")
    n = headers["parents"][0][0] if len(headers["parents"][0]) == 1 else -1
    P = headers["weights"][0][1] if len(headers["weights"][0]) == 2 else -1
    if n < 1 or P < 1:
        raise TailkitError(f"{path}: parents must have shape (n,) and weights (n, P) with n, P >= 1")
    for name, dtype in _DTYPES.items():
        shape, have = headers[name]
        want = tuple(n if s == "n" else P if s == "P" else s for s in _SHAPES.get(name, ("n",)))
        if shape != want:
            raise TailkitError(f"{path}: {name} has shape {shape}; a tree of {n} vertices and {P} particles has {want}")
        if have.kind != np.dtype(dtype).kind:
            raise TailkitError(f"{path}: {name} has dtype {have}; it must be of the type of {np.dtype(dtype)}")


def _check_values(a: dict, path: str | os.PathLike) -> None:
    """The value checks of `Tree.load`, vectorized."""

    def fail(what: str, bad: NDArray[np.bool_]) -> None:
        idx = np.flatnonzero(bad.reshape(len(bad), -1).any(axis=1)) if bad.ndim else np.array([0])
        raise TailkitError(f"{path}: corrupt tree: {what} (vertex {int(idx[0])}, {idx.size} vertices in all)")

    n = len(a["parents"])
    parents = a["parents"].astype(np.int64)
    if parents[0] != -1 or a["kinds"][0] != -1 or a["directions"][0] != 0:
        fail("the root (vertex 0) must have parent -1, kind -1 and direction 0", np.ones(1, bool))
    bad = (parents < 0) | (parents >= np.arange(n))
    bad[0] = False
    if bad.any():
        fail("every parent index must be >= 0 and smaller than its vertex's (parents[i] < i)", bad)
    for name, allowed in (("kinds", (0, 1, 2)), ("directions", (1, -1))):
        bad = ~np.isin(a[name], allowed)
        bad[0] = False
        if bad.any():
            fail(f"{name} codes must be in {allowed}", bad)
    floats = ("states", "robots", "phis", "distances", "particles", "weights", "edge_time", "edge_move_time")
    for name in (*floats, "edge_collision"):
        bad = ~np.isfinite(a[name])
        if bad.any():
            fail(f"{name} must be finite", bad)
    for name, ok in (
        ("edge_time", a["edge_time"] >= 0),
        ("edge_move_time", (a["edge_move_time"] >= 0) & (a["edge_move_time"] <= a["edge_time"])),
        ("distances", a["distances"] >= 0),
        ("edge_collision", (a["edge_collision"] >= 0) & (a["edge_collision"] <= 1)),
        ("weights", a["weights"] >= 0),
    ):
        if not ok.all():
            fail(
                f"{name} out of range (edge_time, distances >= 0; edge_move_time in [0, edge_time]; "
                "edge_collision in [0, 1]; weights >= 0)",
                ~ok,
            )
    path_time = accumulate(parents, a["edge_time"].astype(np.float64))
    if not np.isfinite(path_time).all():
        fail("every path's time must be finite (its edge times sum to infinity)", ~np.isfinite(path_time))
    total = a["weights"].sum(axis=1, dtype=np.float64)
    bad = np.abs(total - 1.0) > 1e-3
    if bad.any():
        fail("each vertex's weights must sum to 1", bad)


def inputs_digest(primitive_set: object, world: object) -> str:
    """SHA-256 of what a tree's predictions depend on: the models' values, the system, the robot's
    primitive settings and the world (text such as a model's source is left out).

    Stored in a grown tree's metadata as ``inputs``; a tree file whose digest differs was grown for
    something else, whatever its file names say.
    """
    doc = json.dumps({"primitive_set": _canonical(primitive_set), "world": _canonical(world)}, sort_keys=True)
    return hashlib.sha256(doc.encode()).hexdigest()


def _canonical(x: object) -> object:
    """A JSON-ready description of dataclasses, arrays and numbers (floats written exactly)."""
    if is_dataclass(x) and not isinstance(x, type):
        out = {f.name: _canonical(getattr(x, f.name)) for f in fields(x) if f.name not in ("name", "source")}
        return {"type": type(x).__name__, **out}
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (tuple, list)):
        return [_canonical(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    if x is None or isinstance(x, (bool, int, float, str)):
        return x
    raise TailkitError(f"cannot describe a {type(x).__name__} for a tree's inputs digest")
