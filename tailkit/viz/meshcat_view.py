"""A 3-D meshcat scene of the arena, the robot, its passive chain tail and the object.

Units are SI (m, rad, s). The scene's ``x``/``y`` are the arena frame of :mod:`tailkit.world` (origin at
the arena centre) and ``z`` points up; the floor's top surface is ``z = 0``.

Scene
-----
The static part is drawn once, when a :class:`MeshcatView` is made: the floor (a thin box the size of
``world.bounds``), four walls around it, and every obstacle extruded to :data:`OBSTACLE_HEIGHT`
(a :class:`~tailkit.world.Rectangle` is a box, a :class:`~tailkit.world.Circle` a cylinder and a
:class:`~tailkit.world.Polygon` a prism built as a triangle mesh). The moving parts are the robot (a
box with a yellow nose at its front, +x), ``n_links`` chain links (cylinders of length ``L / n_links``
lying along their link's heading) and the object. Each moving part has a node whose transform is the
planar pose ``(x, y, theta)``; :meth:`MeshcatView.show` sets those nodes and
:meth:`MeshcatView.animate` records them as a meshcat animation.

The server
----------
meshcat's own launcher serves the web page on every network interface, so :class:`MeshcatView`
starts the same server (``meshcat.servers.zmqserver``) through a short launcher that binds both its
ZeroMQ socket and its web server to ``127.0.0.1`` only. The server process is stopped by
:meth:`MeshcatView.close`, by leaving a ``with`` block, by a finalizer when the view is garbage
collected or the interpreter exits, and, if this process is killed outright (as a Jupyter kernel
often is), by the server itself: it exits as soon as the pipe to its parent closes or its parent
disappears. Its viewer page opens the websocket at the server root as seen from the page's own address
(meshcat's page opens it at the root of the page's host), so the page also works behind a proxy that
serves it under a path of its own.

A browser on another machine than the kernel's (JupyterHub, a remote JupyterLab, an SSH tunnel to
Jupyter's port) cannot reach ``127.0.0.1``. :attr:`MeshcatView.notebook_url` is the viewer's address
through this kernel's own Jupyter server instead, by jupyter-server-proxy's ``/proxy/<host>:<port>/``
route: a path on the server the browser already talks to, behind that server's login, so the page and
its websocket travel through the notebook's own connection and no other user's server is ever named.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import subprocess
import sys
import threading
import time
import urllib.parse
import warnings
import weakref
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
import psutil
from jupyter_core.paths import jupyter_runtime_dir
from numpy.typing import ArrayLike, NDArray

with warnings.catch_warnings():
    # meshcat imports zmq.eventloop.ioloop, which pyzmq deprecates; the warning is not ours to fix.
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    import meshcat.geometry as mg
    import zmq
    from meshcat.animation import Animation
    from meshcat.visualizer import ViewerWindow

from tailkit.errors import GeometryError, ParameterError
from tailkit.shapes import OBJECT_SHAPES, object_outline
from tailkit.system import TailSystem
from tailkit.trajectory import SceneState, Trajectory
from tailkit.validation import polygon_area, positive_number
from tailkit.world import Circle, Obstacle, Polygon, Rectangle, World

__all__ = [
    "HOST",
    "OBJECT_SHAPES",
    "OBSTACLE_HEIGHT",
    "Frame",
    "MeshcatServerError",
    "MeshcatView",
    "ViewerClosedError",
]

HOST = "127.0.0.1"
"""The only address the meshcat server listens on (ZeroMQ and web)."""
"""Accepted ``object_shape`` values; all but the cylinder are prisms of the cylinder's perimeter 2*pi*r."""
OBSTACLE_HEIGHT = 0.1
"""Height (m) to which obstacles are extruded."""
FLOOR_THICKNESS = 0.02
"""Thickness (m) of the floor box; its top is at z = 0."""
WALL_HEIGHT = 0.15
"""Height (m) of the arena walls."""
WALL_THICKNESS = 0.05
"""Thickness (m) of the arena walls, which stand just outside ``world.bounds``."""

CAMERA_ELEVATION = math.radians(60.0)
"""Angle (rad) above the floor from which the camera looks at the scene, from the arena's -y side."""
CAMERA_FOV = math.radians(40.0)
"""The camera's vertical field of view (rad); narrower than meshcat's 75 degrees, so that the far side of
the arena is drawn less shrunk than the near side."""
CAMERA_MARGIN = 0.2
"""Margin (m) the camera leaves around the box it frames."""
CAMERA_END_OFFSET = 0.25
"""How far from the framed box's centre the robot and the object may end a run, as a fraction of the box's
half-size: a quarter keeps them in the middle third of the view, with room for the perspective."""
CAMERA_MOST_HALF = 1.0
"""Largest half-size (m) of the box framed for where a run spent its time: a run of strikes spreads over
most of the arena, and framing all of it draws the 25 cm robot under 30 px across in an output cell. The
robot and the object where the run ended are framed whatever their distance."""

_START_TIMEOUT = 20.0  # s to wait for the server to report its URLs
_REPLY_TIMEOUT = 30.0  # s to wait for the server to answer one request
_STOP_TIMEOUT = 10.0  # s to wait for the killed server to be reaped

_COLOURS = {
    "floor": 0xE6E2D8,
    "wall": 0x5A5A5A,
    "obstacle": 0x8C5A2B,
    "robot": 0x1F77B4,
    "nose": 0xFFCC00,
    "link": 0x3C3C3C,
    "link_alt": 0x7A7A7A,
    "object": 0xD62728,
}

# The server launcher, run as ``python -c``. It is meshcat's own ZMQWebSocketBridge with the web
# server bound to HOST (meshcat binds it to all interfaces), its viewer page opening the websocket
# relative to the page (see the module docstring), silenced once it has printed its URLs, and with
# two watchdogs that end it when the parent goes away without stopping it.
_SERVER_CODE = """\
# tailkit launcher for meshcat.servers.zmqserver, bound to 127.0.0.1 only
import os, re, sys, threading, time
import tornado.web
import meshcat.servers.zmqserver as zmqserver

HOST = {host!r}
PARENT = int(sys.argv[1])
CONNECT = "viewer.connect();"
with open(os.path.join(zmqserver.VIEWER_ROOT, zmqserver.VIEWER_HTML), encoding="utf-8") as f:
    PAGE = f.read()
if CONNECT not in PAGE:
    sys.exit("meshcat's viewer page has no " + repr(CONNECT) + " to point at the page's own server")
# The websocket is the meshcat server's root: the page's folder's parent, whatever path serves it.
PAGE = PAGE.replace(CONNECT, 'viewer.connect(new URL("..", location.href).href.replace(/^http/, "ws"));')


class Page(tornado.web.RequestHandler):
    def get(self):
        self.set_header("Cache-Control", "no-store")
        self.set_header("Content-Type", "text/html; charset=utf-8")
        self.write(PAGE)


class Bridge(zmqserver.ZMQWebSocketBridge):
    def make_app(self):
        app = super().make_app()
        app.add_handlers(".*", [("/static/(?:" + re.escape(zmqserver.VIEWER_HTML) + ")?", Page)])  # before meshcat's
        listen = app.listen

        def listen_on_host(port, **kwargs):
            kwargs["address"] = HOST
            return listen(port, **kwargs)

        app.listen = listen_on_host
        return app


def exit_at_eof():
    try:
        sys.stdin.buffer.read()
    finally:
        os._exit(0)


def exit_when_orphaned():
    while os.getppid() == PARENT:
        time.sleep(0.5)
    os._exit(0)


threading.Thread(target=exit_at_eof, daemon=True).start()
threading.Thread(target=exit_when_orphaned, daemon=True).start()
bridge = Bridge(host=HOST)
print("zmq_url=" + bridge.zmq_url, flush=True)
print("web_url=" + bridge.web_url, flush=True)
devnull = os.open(os.devnull, os.O_WRONLY)
os.dup2(devnull, 1)
os.dup2(devnull, 2)
bridge.run()
"""


class MeshcatServerError(RuntimeError):
    """The meshcat server could not be started or stopped answering."""


class ViewerClosedError(RuntimeError):
    """A :class:`MeshcatView` was used after :meth:`MeshcatView.close`."""


# --------------------------------------------------------------------------------------------------
# Frames
# --------------------------------------------------------------------------------------------------


def _pose_array(value: Any, name: str, shape: tuple[int, ...], expected: str) -> NDArray[np.float64]:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise GeometryError(f"Frame.{name} must be a numeric array of shape {expected}: {exc}") from None
    if arr.ndim != len(shape) or any(s >= 0 and a != s for a, s in zip(arr.shape, shape, strict=True)):
        raise GeometryError(f"Frame.{name} must have shape {expected} (x, y, theta), got shape {arr.shape}")
    if arr.size == 0:
        raise GeometryError(f"Frame.{name} must hold at least one pose, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise GeometryError(f"Frame.{name} must be finite (no NaN or inf); first bad entry at index {bad}")
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class Frame:
    """One instant of a run, to show or animate.

    Attributes:
        t: time (s), a finite number.
        robot: robot pose ``(x, y, theta)`` (m, m, rad), shape (3,).
        links: pose of each chain link's centre ``(x, y, theta)``, shape (n, 3); ``theta`` is the
            link's heading, along which it lies.
        obj: object pose ``(x, y, theta)`` (m, m, rad), shape (3,).

    Arrays are copied and made read-only; a wrong shape or a NaN/inf raises
    :class:`~tailkit.errors.GeometryError`.
    """

    t: float
    robot: NDArray[np.float64]
    links: NDArray[np.float64]
    obj: NDArray[np.float64]

    def __post_init__(self) -> None:
        t = self.t
        if isinstance(t, bool | str) or np.ndim(t) != 0:
            raise GeometryError(f"Frame.t must be a finite number of seconds, got {t!r}")
        try:
            t_val = float(t)
        except (TypeError, ValueError):
            raise GeometryError(f"Frame.t must be a finite number of seconds, got {t!r}") from None
        if not math.isfinite(t_val):
            raise GeometryError(f"Frame.t must be a finite number of seconds, got {t_val!r}")
        object.__setattr__(self, "t", t_val)
        object.__setattr__(self, "robot", _pose_array(self.robot, "robot", (3,), "(3,)"))
        object.__setattr__(self, "links", _pose_array(self.links, "links", (-1, 3), "(n, 3)"))
        object.__setattr__(self, "obj", _pose_array(self.obj, "obj", (3,), "(3,)"))

    @property
    def n_links(self) -> int:
        """Number of chain links in this frame."""
        return int(self.links.shape[0])


def frame_of(scene: SceneState) -> Frame:
    """The current state of a simulation scene as a `Frame`."""
    return Frame(scene.time, scene.robot_pose, scene.link_poses, scene.object_pose)


def trajectory_frames(trajectory: Trajectory) -> list[Frame]:
    """Every recorded sample of a simulation trajectory as a `Frame`, ready for `MeshcatView.animate`."""
    times, robot, links, obj = trajectory.arrays()
    return [Frame(t, r, lk, o) for t, r, lk, o in zip(times, robot, links, obj, strict=True)]


# --------------------------------------------------------------------------------------------------
# Geometry helpers
# --------------------------------------------------------------------------------------------------


def _pose_matrix(x: float, y: float, theta: float, z: float = 0.0) -> NDArray[np.float64]:
    """Homogeneous 4x4 transform: rotation ``theta`` (rad) about z, then translation ``(x, y, z)`` (m)."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0, x], [s, c, 0.0, y], [0.0, 0.0, 1.0, z], [0.0, 0.0, 0.0, 1.0]])


# meshcat cylinders run along their local y axis: these turn them to stand up (z) or lie along x.
_Y_TO_Z = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
_Y_TO_X = _pose_matrix(0.0, 0.0, -0.5 * math.pi)


def _translation(x: float, y: float, z: float) -> NDArray[np.float64]:
    out = np.eye(4)
    out[:3, 3] = (x, y, z)
    return out


def _triangulate(vertices: ArrayLike) -> NDArray[np.intp]:
    """Ear-clipping triangulation of a simple polygon (k, 2): (k - 2 or fewer, 3) vertex indices.

    Works for convex and non-convex polygons of either orientation; every triangle is returned
    counter-clockwise. Vertices lying on the segment between their neighbours are skipped.
    """
    v = np.asarray(vertices, dtype=float)
    idx = list(range(len(v)))
    if polygon_area(v) < 0.0:
        idx.reverse()
    scale = float(np.max(np.ptp(v, axis=0)))
    eps = 1e-12 * scale * scale
    tris: list[tuple[int, int, int]] = []
    while len(idx) > 3:
        m = len(idx)
        for i in range(m):
            p, c, n = idx[i - 1], idx[i], idx[(i + 1) % m]
            a, b, d = v[p], v[c], v[n]
            cross = (b[0] - a[0]) * (d[1] - b[1]) - (b[1] - a[1]) * (d[0] - b[0])
            if abs(cross) <= eps:  # c lies on the segment p -> n: drop it, no triangle needed
                idx.pop(i)
                break
            if cross < 0.0:  # reflex vertex
                continue
            others = v[[j for j in idx if j not in (p, c, n)]]
            if len(others):
                e1 = (b[0] - a[0]) * (others[:, 1] - a[1]) - (b[1] - a[1]) * (others[:, 0] - a[0])
                e2 = (d[0] - b[0]) * (others[:, 1] - b[1]) - (d[1] - b[1]) * (others[:, 0] - b[0])
                e3 = (a[0] - d[0]) * (others[:, 1] - d[1]) - (a[1] - d[1]) * (others[:, 0] - d[0])
                if np.any((e1 >= -eps) & (e2 >= -eps) & (e3 >= -eps)):
                    continue  # another vertex inside or on this ear
            tris.append((p, c, n))
            idx.pop(i)
            break
        else:  # pragma: no cover - a simple polygon always has an ear
            raise GeometryError("cannot triangulate the polygon (is it simple?)")
    a, b, d = v[idx[0]], v[idx[1]], v[idx[2]]
    if abs((b[0] - a[0]) * (d[1] - b[1]) - (b[1] - a[1]) * (d[0] - b[0])) > eps:
        tris.append((idx[0], idx[1], idx[2]))
    return np.array(tris, dtype=np.intp).reshape(-1, 3)


class _FlatMeshGeometry(mg.TriangularMeshGeometry):
    """A triangle mesh that also sends per-vertex normals (meshcat does not compute them)."""

    def __init__(self, vertices: NDArray[np.float64], faces: NDArray[np.intp], normals: NDArray[np.float64]):
        super().__init__(vertices, faces)
        self.normals = np.asarray(normals, dtype=np.float32)

    def lower(self, object_data: Any) -> dict[str, Any]:
        data = super().lower(object_data)
        data["data"]["attributes"]["normal"] = mg.pack_numpy_array(self.normals.T)
        return data


def _prism(vertices: ArrayLike, z0: float, z1: float) -> _FlatMeshGeometry:
    """A flat-shaded prism over the simple polygon ``vertices`` (k, 2) (m) from ``z0`` to ``z1`` (m)."""
    v = np.asarray(vertices, dtype=float)
    if polygon_area(v) < 0.0:
        v = v[::-1]
    tris = _triangulate(v)
    corners: list[NDArray[np.float64]] = []
    normals: list[NDArray[np.float64]] = []
    for z, order, nz in ((z1, [0, 1, 2], 1.0), (z0, [0, 2, 1], -1.0)):
        pts = v[tris[:, order]].reshape(-1, 2)
        corners.append(np.column_stack([pts, np.full(len(pts), z)]))
        normals.append(np.tile([0.0, 0.0, nz], (len(pts), 1)))
    w = np.roll(v, -1, axis=0)
    edge = w - v
    out = np.column_stack([edge[:, 1], -edge[:, 0], np.zeros(len(v))])
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    lo = np.column_stack([v, np.full(len(v), z0)])
    lo_next = np.column_stack([w, np.full(len(v), z0)])
    hi = np.column_stack([v, np.full(len(v), z1)])
    hi_next = np.column_stack([w, np.full(len(v), z1)])
    sides = np.stack([lo, lo_next, hi_next, lo, hi_next, hi], axis=1).reshape(-1, 3)
    corners.append(sides)
    normals.append(np.repeat(out, 6, axis=0))
    verts = np.concatenate(corners)
    faces = np.arange(len(verts), dtype=np.intp).reshape(-1, 3)
    return _FlatMeshGeometry(verts, faces, np.concatenate(normals))


# --------------------------------------------------------------------------------------------------
# Server process
# --------------------------------------------------------------------------------------------------


def _start_server(timeout: float) -> tuple[subprocess.Popen[bytes], str, str]:
    """Start the 127.0.0.1-only meshcat server; return the process, its ZeroMQ URL and web URL."""
    env = dict(os.environ)
    meshcat_root = os.path.dirname(os.path.dirname(os.path.abspath(meshcat.__file__)))
    env["PYTHONPATH"] = os.pathsep.join(p for p in (meshcat_root, env.get("PYTHONPATH", "")) if p)
    args = [sys.executable, "-u", "-W", "ignore::DeprecationWarning", "-c", _SERVER_CODE.format(host=HOST)]
    proc = subprocess.Popen(
        [*args, str(os.getpid())],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
        start_new_session=True,  # an interrupt in a notebook must not take the server down
    )
    lines: list[str] = []

    def read_urls() -> None:
        assert proc.stdout is not None
        for _ in range(2):
            line = proc.stdout.readline()
            if not line:
                return
            lines.append(line.decode("utf-8", "replace").strip())

    reader = threading.Thread(target=read_urls, daemon=True)
    reader.start()
    reader.join(timeout)
    ok = len(lines) == 2 and lines[0].startswith("zmq_url=") and lines[1].startswith("web_url=")
    if not ok:
        alive = proc.poll() is None
        _stop_process(proc)
        assert proc.stderr is not None
        err = proc.stderr.read().decode("utf-8", "replace").strip()
        proc.stderr.close()
        why = f"did not report its URLs within {timeout:g} s" if alive else f"exited with code {proc.returncode}"
        raise MeshcatServerError(f"the meshcat server {why}" + (f":\n{err}" if err else ""))
    for stream in (proc.stdout, proc.stderr):
        if stream is not None:
            stream.close()
    return proc, lines[0].split("=", 1)[1], lines[1].split("=", 1)[1]


def _notebook_server() -> dict[str, Any] | None:
    """The info of the Jupyter server that runs this kernel, or None when no Jupyter server runs it.

    A Jupyter server writes ``jpserver-<pid>.json`` (its URL and ``base_url``) to the runtime folder its
    kernels inherit; the one of a process above this one is this kernel's own server, never another
    user's or another server on the same machine.
    """
    runtime = Path(jupyter_runtime_dir())
    try:
        ancestors = psutil.Process().parents()
    except psutil.Error:
        return None
    for proc in ancestors:
        info = runtime / f"jpserver-{proc.pid}.json"
        with contextlib.suppress(OSError, ValueError):
            data = json.loads(info.read_text(encoding="utf-8"))
            if isinstance(data, dict) and isinstance(data.get("base_url"), str):
                return data
    return None


def _stop_process(proc: subprocess.Popen[bytes]) -> None:
    """Kill the server process and reap it (idempotent)."""
    if proc.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            proc.kill()
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=_STOP_TIMEOUT)
    if proc.stdin is not None and not proc.stdin.closed:
        with contextlib.suppress(OSError):
            proc.stdin.close()


class _LocalWindow(ViewerWindow):
    """A meshcat ViewerWindow talking to the server we started, with timeouts instead of hangs."""

    def __init__(self, proc: subprocess.Popen[bytes], zmq_url: str, web_url: str, timeout: float) -> None:
        # ViewerWindow.__init__ would print the URL and open a second socket; set the fields directly.
        self.server_proc = proc
        self.zmq_url = zmq_url
        self.web_url = web_url
        self.timeout_ms = int(1000 * timeout)
        self.zmq_socket: zmq.Socket[bytes] | None = None
        self.connect_zmq()

    def connect_zmq(self) -> None:
        self.close_socket()
        sock = self.context.socket(zmq.REQ)
        sock.setsockopt(zmq.LINGER, 0)
        sock.setsockopt(zmq.RCVTIMEO, self.timeout_ms)
        sock.setsockopt(zmq.SNDTIMEO, self.timeout_ms)
        sock.connect(self.zmq_url)
        self.zmq_socket = sock

    def close_socket(self) -> None:
        sock = getattr(self, "zmq_socket", None)
        if sock is not None and not sock.closed:
            sock.close(linger=0)
        self.zmq_socket = None

    def _guard(self, method: Any, *args: Any) -> Any:
        if self.server_proc.poll() is not None:
            raise MeshcatServerError(f"the meshcat server has exited (code {self.server_proc.returncode})")
        try:
            return method(self, *args)
        except zmq.Again:
            self.connect_zmq()  # a REQ socket that missed its reply cannot be reused
            raise MeshcatServerError(f"the meshcat server did not answer within {self.timeout_ms / 1000:g} s") from None

    def send(self, command: Any) -> None:
        self._guard(ViewerWindow.send, command)

    def get_scene(self) -> str:
        return self._guard(ViewerWindow.get_scene)


def _shutdown(window: _LocalWindow) -> None:
    """Finalizer: close the socket, then kill and reap the server. Holds no reference to the view."""
    window.close_socket()
    _stop_process(window.server_proc)


# --------------------------------------------------------------------------------------------------
# The view
# --------------------------------------------------------------------------------------------------


class MeshcatView:
    """A meshcat scene of ``world`` with the robot, an ``n_links`` chain tail and the object.

    Args:
        world: the arena and its obstacles.
        system: physical parameters; the tail length ``L`` (m) sets the link length ``L / n_links``
            and the object radius ``r`` (m) sets the object's size.
        n_links: number of chain links every :class:`Frame` must carry (integer >= 1).
        object_shape: one of :data:`OBJECT_SHAPES`. ``"cylinder"`` has radius ``r``; ``"square"``,
            ``"triangle"`` and ``"star"`` are prisms with the same perimeter ``2 * pi * r``.
        robot_size: robot box ``(length, width, height)`` (m), length along the robot's heading.
        link_radius: radius (m) of each link's cylinder.
        object_height: height (m) of the object.
        start_timeout: seconds to wait for the server to start.

    The server is started, bound to ``127.0.0.1``, and the static scene drawn when the view is made.
    Use it as a context manager, or call :meth:`close`; a finalizer stops the server if neither
    happens. Methods of a closed view raise :class:`ViewerClosedError`.

    Example::

        with MeshcatView(World.fig12(), TailSystem.paper(), n_links=20) as view:
            view.animate(frames, fps=30)
            view.export_html("run.html")
    """

    def __init__(
        self,
        world: World,
        system: TailSystem,
        n_links: int,
        object_shape: str = "cylinder",
        robot_size: Sequence[float] = (0.25, 0.15, 0.08),
        *,
        link_radius: float = 0.01,
        object_height: float = 0.08,
        start_timeout: float = _START_TIMEOUT,
    ) -> None:
        if not isinstance(world, World):
            raise GeometryError(f"world must be a tailkit.world.World, got {type(world).__name__}")
        if not isinstance(system, TailSystem):
            raise ParameterError(f"system must be a tailkit.system.TailSystem, got {type(system).__name__}")
        if isinstance(n_links, bool) or not isinstance(n_links, int | np.integer) or n_links < 1:
            raise GeometryError(f"n_links must be an integer >= 1, got {n_links!r}")
        if not isinstance(object_shape, str) or object_shape not in OBJECT_SHAPES:
            raise GeometryError(f"unknown object_shape {object_shape!r}; allowed: {', '.join(OBJECT_SHAPES)}")
        try:
            size = tuple(robot_size)
        except TypeError:
            size = ()
        if len(size) != 3:
            raise GeometryError(f"robot_size must be (length, width, height) in m, got {robot_size!r}")
        names = ("robot_size[0] (length)", "robot_size[1] (width)", "robot_size[2] (height)")
        self._robot_size = tuple(positive_number(s, n) for s, n in zip(size, names, strict=True))
        self._link_radius = positive_number(link_radius, "link_radius")
        self._object_height = positive_number(object_height, "object_height")
        start_timeout = positive_number(start_timeout, "start_timeout", unit="s")
        self._world = world
        self._system = system
        self._n_links = int(n_links)
        self._object_shape = object_shape

        proc, zmq_url, web_url = _start_server(start_timeout)
        self._window = _LocalWindow(proc, zmq_url, web_url, _REPLY_TIMEOUT)
        self._finalizer = weakref.finalize(self, _shutdown, self._window)
        self._vis = meshcat.Visualizer(window=self._window)
        try:
            self._draw_static()
        except BaseException:
            self.close()
            raise

    # ----- properties ---------------------------------------------------------------------------

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has stopped the server."""
        return not self._finalizer.alive

    @property
    def url(self) -> str:
        """The viewer's web URL (``http://127.0.0.1:<port>/static/``)."""
        self._require_open()
        return str(self._window.web_url)

    @property
    def notebook_url(self) -> str:
        """The viewer's address for an output cell, wherever the browser runs.

        Under a Jupyter server (JupyterLab, Notebook, JupyterHub) it is the path
        ``<base_url>proxy/127.0.0.1:<port>/static/`` on this kernel's own server, which jupyter-server-proxy
        forwards, page and websocket, to the meshcat server: the browser reaches it through the address it
        uses for Jupyter (a JupyterHub, a forwarded port). Without a Jupyter server it is :attr:`url`.
        """
        self._require_open()
        server = _notebook_server()
        if server is None:
            return self.url
        port = urllib.parse.urlsplit(self._window.web_url).port
        return f"{server['base_url'].rstrip('/')}/proxy/{HOST}:{port}/static/"

    @property
    def server_pid(self) -> int:
        """Process id of the meshcat server."""
        self._require_open()
        return int(self._window.server_proc.pid)

    @property
    def visualizer(self) -> meshcat.Visualizer:
        """The underlying ``meshcat.Visualizer``, for drawing extra things."""
        self._require_open()
        return self._vis

    @property
    def n_links(self) -> int:
        """Number of chain links in the scene."""
        return self._n_links

    @property
    def link_length(self) -> float:
        """Length (m) of one chain link, ``L / n_links``."""
        return self._system.L / self._n_links

    # ----- life cycle ---------------------------------------------------------------------------

    def __enter__(self) -> MeshcatView:
        self._require_open()
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def close(self) -> None:
        """Kill the meshcat server and wait for it to exit. Calling it again does nothing."""
        self._finalizer()

    def __repr__(self) -> str:
        state = "closed" if self.closed else self._window.web_url
        return f"MeshcatView(n_links={self._n_links}, object_shape={self._object_shape!r}, {state})"

    def _require_open(self) -> None:
        if self.closed:
            raise ViewerClosedError(
                "this MeshcatView is closed (its meshcat server was stopped); make a new MeshcatView"
            )

    # ----- drawing ------------------------------------------------------------------------------

    def _put(self, path: str, geometry: Any, colour: int, transform: NDArray[np.float64] | None = None) -> None:
        node = self._vis[path]
        node.set_object(geometry, mg.MeshLambertMaterial(color=colour))
        if transform is not None:
            node.set_transform(transform)

    def _draw_static(self) -> None:
        vis = self._vis
        vis["/Grid"].set_property("visible", False)  # the floor replaces meshcat's grid
        vis["/Axes"].set_property("visible", False)  # and the arena's walls show its frame
        xmin, ymin, xmax, ymax = self._world.bounds
        self.look_at((xmin, ymin, xmax, ymax))

        w, h = xmax - xmin, ymax - ymin
        cx, cy = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
        self._put(
            "arena/floor",
            mg.Box([w, h, FLOOR_THICKNESS]),
            _COLOURS["floor"],
            _translation(cx, cy, -0.5 * FLOOR_THICKNESS),
        )
        t, zw = WALL_THICKNESS, 0.5 * WALL_HEIGHT
        walls = {
            "north": ([w + 2 * t, t, WALL_HEIGHT], (cx, ymax + 0.5 * t)),
            "south": ([w + 2 * t, t, WALL_HEIGHT], (cx, ymin - 0.5 * t)),
            "east": ([t, h, WALL_HEIGHT], (xmax + 0.5 * t, cy)),
            "west": ([t, h, WALL_HEIGHT], (xmin - 0.5 * t, cy)),
        }
        for name, (size, (x, y)) in walls.items():
            self._put(f"arena/walls/{name}", mg.Box(size), _COLOURS["wall"], _translation(x, y, zw))

        for i, obs in enumerate(self._world.obstacles):
            self._draw_obstacle(f"obstacles/{i:03d}", obs)

        length, width, height = self._robot_size
        self._put("robot/body", mg.Box([length, width, height]), _COLOURS["robot"], _translation(0, 0, 0.5 * height))
        nose = 0.2 * length
        self._put(
            "robot/nose",
            mg.Box([nose, 0.6 * width, 0.25 * height]),
            _COLOURS["nose"],
            _translation(0.5 * (length - nose), 0.0, 1.125 * height),
        )

        link = mg.Cylinder(self.link_length, self._link_radius)
        lift = _translation(0.0, 0.0, self._link_radius) @ _Y_TO_X
        for i in range(self._n_links):
            colour = _COLOURS["link"] if i % 2 == 0 else _COLOURS["link_alt"]
            self._put(f"tail/{self._link_name(i)}/body", link, colour, lift)

        r, zh = self._system.r, self._object_height
        if self._object_shape == "cylinder":
            self._put("object/body", mg.Cylinder(zh, r), _COLOURS["object"], _translation(0, 0, 0.5 * zh) @ _Y_TO_Z)
        else:
            self._put("object/body", _prism(object_outline(self._object_shape, r), 0.0, zh), _COLOURS["object"])  # type: ignore[arg-type]

    def _draw_obstacle(self, path: str, obs: Obstacle) -> None:
        hz = OBSTACLE_HEIGHT
        if isinstance(obs, Rectangle):
            cx, cy = (float(c) for c in obs.center)
            sx, sy = (float(s) for s in obs.size)
            self._put(path, mg.Box([sx, sy, hz]), _COLOURS["obstacle"], _pose_matrix(cx, cy, obs.angle, 0.5 * hz))
        elif isinstance(obs, Circle):
            cx, cy = (float(c) for c in obs.center)
            self._put(path, mg.Cylinder(hz, obs.radius), _COLOURS["obstacle"], _translation(cx, cy, 0.5 * hz) @ _Y_TO_Z)
        elif isinstance(obs, Polygon):
            self._put(path, _prism(obs.vertices, 0.0, hz), _COLOURS["obstacle"], np.eye(4))
        else:
            raise GeometryError(f"cannot draw obstacle of type {type(obs).__name__}; use Rectangle, Circle or Polygon")

    def _link_name(self, i: int) -> str:
        return f"link_{i:0{len(str(self._n_links - 1))}d}"

    def _node_paths(self) -> list[str]:
        """Paths of the moving nodes, in the order of :meth:`_stack` rows: robot, links, object."""
        return ["robot", *(f"tail/{self._link_name(i)}" for i in range(self._n_links)), "object"]

    def _stack(self, frame: Any, where: str = "frame") -> NDArray[np.float64]:
        """The (n_links + 2, 3) poses of a validated frame: robot, links, object."""
        if not isinstance(frame, Frame):
            raise GeometryError(f"{where} must be a tailkit.viz.meshcat_view.Frame, got {type(frame).__name__}")
        if frame.n_links != self._n_links:
            raise GeometryError(
                f"{where}.links has {frame.n_links} links but this view was made with n_links={self._n_links}"
            )
        return np.vstack([frame.robot, frame.links, frame.obj])

    # ----- public drawing -----------------------------------------------------------------------

    def look_at(self, box: Sequence[float], aspect: float = 2.0) -> None:
        """Point the camera at the floor box ``(xmin, ymin, xmax, ymax)`` (m) and fit the box in the view.

        The camera looks at the box's centre from its -y side, :data:`CAMERA_ELEVATION` above the floor,
        from the nearest distance at which the box and :data:`CAMERA_MARGIN` around it fit in a view
        ``aspect`` times as wide as it is high (an output cell's iframe is about 2). meshcat's orbit
        controls turn about the world origin, so the scene is shifted to put the box's centre there.
        """
        self._require_open()
        try:
            xmin, ymin, xmax, ymax = (float(v) for v in box)
        except (TypeError, ValueError):
            raise GeometryError(f"box must be (xmin, ymin, xmax, ymax) in m, got {box!r}") from None
        if not all(math.isfinite(v) for v in (xmin, ymin, xmax, ymax)) or xmin > xmax or ymin > ymax:
            raise GeometryError(f"box must be finite with xmin <= xmax and ymin <= ymax, got {box!r}")
        aspect = positive_number(aspect, "aspect")
        hw, hh = 0.5 * (xmax - xmin) + CAMERA_MARGIN, 0.5 * (ymax - ymin) + CAMERA_MARGIN
        tan, sin, cos = math.tan(0.5 * CAMERA_FOV), math.sin(CAMERA_ELEVATION), math.cos(CAMERA_ELEVATION)
        # A floor point (x, y) relative to the centre lies at depth d + y cos(e), height y sin(e) and
        # offset x from the view axis; the near edge y = -hh is the tightest, in height and in width.
        distance = max(hh * (sin / tan + cos), hw / (tan * aspect) + hh * cos)
        self._vis.set_transform(_translation(-0.5 * (xmin + xmax), -0.5 * (ymin + ymax), 0.0))
        # The camera's node is y-up: (x, y, z) there is (x, -z, y) in the scene, behind -y and above.
        camera = self._vis["/Cameras/default/rotated/<object>"]
        camera.set_property("fov", math.degrees(CAMERA_FOV))
        camera.set_property("position", [0.0, distance * sin, distance * cos])

    def show(self, frame: Frame) -> None:
        """Move the robot, the links and the object to the poses of ``frame``; they rest on the floor."""
        self._require_open()
        poses = self._stack(frame)
        for path, (x, y, th) in zip(self._node_paths(), poses, strict=True):
            self._vis[path].set_transform(_pose_matrix(x, y, th))

    def live(self, fps: float = 30.0, speedup: float | None = None) -> Callable[[SceneState], None]:
        """A listener that shows a running simulation: subscribe it to a `tailkit.sim.robot.SimulatedRobot`.

        It redraws at most ``fps`` times a wall-clock second. With ``speedup`` (e.g. 1.0 for real time),
        it also waits so that simulated time runs at most ``speedup`` times wall-clock time, for watching;
        by default the simulation runs as fast as it can.
        """
        fps = positive_number(fps, "fps", unit="frames per second")
        pace = None if speedup is None else positive_number(speedup, "speedup")
        state: dict[str, Any] = {"shown": -math.inf, "t0": None}

        def listener(scene: SceneState) -> None:
            now = time.perf_counter()
            if state["t0"] is None:
                state["t0"] = (now, scene.time)
            if pace is not None:
                wall0, sim0 = state["t0"]
                ahead = (scene.time - sim0) / pace - (now - wall0)
                if ahead > 0:
                    time.sleep(ahead)
                    now = time.perf_counter()
            if now - state["shown"] >= 1.0 / fps:
                self.show(frame_of(scene))
                state["shown"] = now

        return listener

    def animate(self, frames: Iterable[Frame], fps: float = 30.0, *, play: bool = True, repetitions: int = 1) -> int:
        """Record ``frames`` as a meshcat animation played at ``fps`` (frames per second).

        The frames' times (s) must increase strictly. They are resampled to ``fps`` by linear
        interpolation of every pose (angles along the shorter way round), from the first frame's
        time to the last one's. The animation replaces any previous one. ``repetitions`` is how many
        times the browser plays it. Returns the number of recorded animation frames.

        The scene is left at the last frame, so a view recorded with ``play=False`` shows where the run
        ended until it is played. The camera (:meth:`look_at`) frames a box the size of the 5-95 % range of the
        run's poses, placed so that the robot and the object where the run ended are in the middle of the view.
        """
        self._require_open()
        fps = positive_number(fps, "fps", unit="frames per second")
        if isinstance(repetitions, bool) or not isinstance(repetitions, int | np.integer) or repetitions < 1:
            raise GeometryError(f"repetitions must be an integer >= 1, got {repetitions!r}")
        if isinstance(frames, Frame):
            raise GeometryError("frames must be a sequence of Frame, got a single Frame (use show())")
        frame_list = list(frames)
        if not frame_list:
            raise GeometryError("frames must hold at least one Frame, got none")
        poses = np.stack([self._stack(f, f"frames[{i}]") for i, f in enumerate(frame_list)])
        times = np.array([f.t for f in frame_list])
        steps = np.diff(times)
        if np.any(steps <= 0.0):
            i = int(np.argmax(steps <= 0.0))
            raise GeometryError(
                f"frame times must increase strictly; frames[{i + 1}].t = {times[i + 1]:g} s "
                f"follows frames[{i}].t = {times[i]:g} s"
            )
        samples = self._resample(times, poses, fps)
        anim = Animation(default_framerate=fps)
        paths = self._node_paths()
        for k, pose_k in enumerate(samples):
            with anim.at_frame(self._vis, k) as at:
                for path, (x, y, th) in zip(paths, pose_k, strict=True):
                    at[path].set_transform(_pose_matrix(x, y, th))
        self._vis.set_animation(anim, play=play, repetitions=int(repetitions))
        self.show(frame_list[-1])  # a paused animation applies no frame: this pose is what shows
        self.look_at(self._run_box(poses))
        return len(samples)

    @staticmethod
    def _run_box(poses: NDArray[np.float64]) -> tuple[float, float, float, float]:
        """The floor box (m) the camera frames for a run's poses (F, m, 3): robot first, object last.

        Its size is the 5-95 % range of every pose (where the run spends its time, so one long approach leg
        does not shrink the robot and the object to a few pixels), at most :data:`CAMERA_MOST_HALF` each
        way from its centre, or larger when the run ends with the robot
        and the object far apart. A paused replay shows the last frame, so the box is centred as near the
        range's centre as keeps the robot and the object there within :data:`CAMERA_END_OFFSET` of the box's
        half-size from its centre: in the middle of the view, with as much of the run around them as fits.
        """
        xy = poses[..., :2].reshape(-1, 2)
        lo, hi = np.percentile(xy, 5, axis=0), np.percentile(xy, 95, axis=0)
        robot, obj = poses[-1, 0, :2], poses[-1, -1, :2]
        half = np.maximum(
            np.minimum(0.5 * (hi - lo), CAMERA_MOST_HALF), np.abs(robot - obj) / (2.0 * CAMERA_END_OFFSET)
        )
        reach = CAMERA_END_OFFSET * half
        centre = np.clip(0.5 * (lo + hi), np.maximum(robot, obj) - reach, np.minimum(robot, obj) + reach)
        return (*(centre - half), *(centre + half))

    @staticmethod
    def _resample(times: NDArray[np.float64], poses: NDArray[np.float64], fps: float) -> NDArray[np.float64]:
        """Poses (F, m, 3) at times (F,) resampled to ``fps``: (K, m, 3)."""
        if len(times) == 1:
            return poses.copy()
        n = int(math.floor((times[-1] - times[0]) * fps + 1e-9)) + 1
        at = times[0] + np.arange(n) / fps
        unwrapped = poses.copy()
        unwrapped[..., 2] = np.unwrap(poses[..., 2], axis=0)
        i = np.clip(np.searchsorted(times, at, side="right") - 1, 0, len(times) - 2)
        w = ((at - times[i]) / (times[i + 1] - times[i]))[:, None, None]
        return (1.0 - w) * unwrapped[i] + w * unwrapped[i + 1]

    def static_html(self) -> str:
        """A self-contained HTML page of the current scene, animation included: meshcat's viewer (0.85 MB),
        then the scene and the animation (notebook 07's run, 449 frames of 22 moving parts: 2.1 MB in all)."""
        self._require_open()
        return str(self._vis.static_html())

    def export_html(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`static_html` to ``path`` (UTF-8), making its folder if needed, and return the path.

        Shown in an output cell by a relative path (``IFrame("replays/run.html")``), the file plays in any
        browser that shows the notebook, and the notebook stays small.
        """
        html = self.static_html()
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(html, encoding="utf-8")
        return out
