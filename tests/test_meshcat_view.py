"""Tests of the meshcat viewer: server life cycle and binding, scene contents, frames and errors."""

from __future__ import annotations

import base64
import gc
import json
import math
import os
import re
import secrets
import signal
import subprocess
import sys
import textwrap
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import psutil  # test extra
import pytest
import umsgpack  # meshcat's own dependency (u-msgpack-python)
import websocket  # jupyter-server's dependency (websocket-client)

from tailkit.command import Command
from tailkit.errors import GeometryError
from tailkit.shapes import object_outline
from tailkit.system import TailSystem
from tailkit.validation import polygon_area
from tailkit.viz import meshcat_view as mv
from tailkit.viz.meshcat_view import OBJECT_SHAPES, Frame, MeshcatView, ViewerClosedError
from tailkit.world import Circle, Polygon, Rectangle, World

MARKER = "meshcat.servers.zmqserver"
N_LINKS = 6
SYSTEM = TailSystem.paper()
NONCONVEX = [[-2.0, -1.5], [-1.0, -1.5], [-1.5, -1.2], [-1.0, -0.8], [-2.0, -0.8]]
WORLD = World.fig12().with_obstacles(
    Circle((1.5, 1.0), 0.3), Polygon(NONCONVEX), Rectangle((1.8, -1.5), (0.4, 0.2), angle=0.5)
)


# --------------------------------------------------------------------------------------------------
# Process bookkeeping: every test must leave no meshcat server behind
# --------------------------------------------------------------------------------------------------


def _servers() -> dict[int, Any]:
    """Live meshcat server processes descended from this test process, by pid."""
    out = {}
    for proc in psutil.Process().children(recursive=True):
        try:
            if MARKER in " ".join(proc.cmdline()):
                out[proc.pid] = proc
        except (psutil.NoSuchProcess, psutil.AccessDenied, psutil.ZombieProcess):
            continue
    return out


def _kill(procs: list[Any]) -> None:
    for proc in procs:
        try:
            proc.kill()
        except psutil.NoSuchProcess:
            continue
    psutil.wait_procs(procs, timeout=5)


@pytest.fixture(autouse=True)
def no_leaked_servers() -> Iterator[None]:
    before = set(_servers())
    yield
    # A full collection runs the finalizers of forgotten views; it costs up to a second on the suite's heap,
    # so it runs only when a new server is alive to be stopped.
    leaked = [p for pid, p in _servers().items() if pid not in before]
    if leaked:
        gc.collect()
        leaked = [p for pid, p in _servers().items() if pid not in before]
    _kill(leaked)  # never leak, even when the test failed
    assert not leaked, f"meshcat server(s) left running: {[p.pid for p in leaked]}"


@pytest.fixture
def view() -> Iterator[MeshcatView]:
    with MeshcatView(WORLD, SYSTEM, N_LINKS) as v:
        yield v


def _frame(t: float = 0.0, n: int = N_LINKS, shift: float = 0.0) -> Frame:
    links = np.column_stack([np.linspace(-0.9, -0.3, n) + shift, np.full(n, 0.8), np.zeros(n)])
    return Frame(t=t, robot=[-0.2 + shift, 0.8, 0.1], links=links, obj=[0.5, -0.5, 0.0])


def _web_port(url: str) -> int:
    """The port of a viewer URL ``http://127.0.0.1:<port>/static/``."""
    return int(url.rsplit(":", 1)[1].split("/")[0])


def _commands(html: str) -> list[dict[str, Any]]:
    """The meshcat commands embedded (base64 msgpack) in a static HTML page."""
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


# --------------------------------------------------------------------------------------------------
# Server life cycle and binding
# --------------------------------------------------------------------------------------------------


def test_view_starts_a_server_and_close_stops_it() -> None:
    v = MeshcatView(World.paper(), SYSTEM, N_LINKS)
    pid = v.server_pid
    assert pid in _servers()
    assert v.url.startswith("http://127.0.0.1:") and v.url.endswith("/static/")
    assert not v.closed
    v.close()
    assert v.closed
    assert pid not in _servers() and not psutil.pid_exists(pid)
    v.close()  # idempotent


def test_context_manager_stops_server_even_on_error() -> None:
    with pytest.raises(KeyError), MeshcatView(World.paper(), SYSTEM, N_LINKS) as v:
        pid = v.server_pid
        raise KeyError("boom")
    assert v.closed and not psutil.pid_exists(pid)


def test_finalizer_stops_server_of_a_forgotten_view() -> None:
    v = MeshcatView(World.paper(), SYSTEM, N_LINKS)
    pid = v.server_pid
    del v
    gc.collect()
    assert not psutil.pid_exists(pid)


def test_server_exits_when_its_parent_is_killed(tmp_path: Path) -> None:
    """The Jupyter case: the kernel is killed outright, so no finalizer or atexit handler runs."""
    script = tmp_path / "hard_kill.py"
    script.write_text(
        textwrap.dedent(
            """
            import os, signal
            from tailkit.system import TailSystem
            from tailkit.viz.meshcat_view import MeshcatView
            from tailkit.world import World
            view = MeshcatView(World.paper(), TailSystem.paper(), 3)
            print(view.server_pid, flush=True)
            os.kill(os.getpid(), signal.SIGKILL)
            """
        )
    )
    # Hang guards, not speed tests: on a loaded machine starting the script or noticing the parent's death
    # can take far longer than usual; the loop ends as soon as the server has gone.
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=600)
    pid = int(run.stdout.split()[0])
    try:
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline and psutil.pid_exists(pid):
            try:
                if psutil.Process(pid).status() == psutil.STATUS_ZOMBIE:
                    break
            except psutil.NoSuchProcess:
                break
            time.sleep(0.05)
        alive = psutil.pid_exists(pid) and psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    finally:
        try:
            orphan = psutil.Process(pid)
            if MARKER in " ".join(orphan.cmdline()):
                _kill([orphan])
        except (psutil.NoSuchProcess, psutil.ZombieProcess, psutil.AccessDenied):
            pass
    assert not alive, "the meshcat server outlived its killed parent"


def test_server_listens_on_loopback_only(view: MeshcatView) -> None:
    listening = [c for c in psutil.Process(view.server_pid).net_connections("inet") if c.status == psutil.CONN_LISTEN]
    web_port = _web_port(view.url)
    assert {c.laddr.port for c in listening} >= {web_port}
    assert len(listening) >= 2, "expected the ZeroMQ and the web listeners"
    assert {c.laddr.ip for c in listening} == {"127.0.0.1"}, listening
    with urllib.request.urlopen(view.url, timeout=5) as page:  # the viewer page is served
        assert page.status == 200
        assert "meshcat" in page.read().decode("utf-8", "replace").lower()


_NOTEBOOK_URL_SCRIPT = """
import os, sys
from tailkit.system import TailSystem
from tailkit.viz.meshcat_view import MeshcatView
from tailkit.world import World
with MeshcatView(World.paper(), TailSystem.paper(), 3) as view:
    print(view.url)
    for runtime in sys.argv[1:]:
        os.environ["JUPYTER_RUNTIME_DIR"] = runtime
        print(view.notebook_url)
"""


def _urls_under(*listings: tuple[Path, dict[int, dict[str, Any]]]) -> tuple[str, list[str]]:
    """One view's ``url`` and its ``notebook_url`` under each runtime folder, listing servers by pid, in one
    child process (one meshcat server)."""
    for runtime, servers in listings:
        runtime.mkdir(exist_ok=True)
        for pid, info in servers.items():
            (runtime / f"jpserver-{pid}.json").write_text(json.dumps(info))
    script = [sys.executable, "-c", _NOTEBOOK_URL_SCRIPT, *(str(runtime) for runtime, _ in listings)]
    run = subprocess.run(script, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    url, *notebook_urls = run.stdout.split()
    return url, notebook_urls


def test_notebook_url_goes_through_the_kernels_own_jupyter_server(tmp_path: Path) -> None:
    """Under a Jupyter server (here this test process, the child's parent) the view's address is a path on
    that server; another server on the machine (a process that is no ancestor of the kernel) is never named."""
    sibling = subprocess.Popen([sys.executable, "-c", "pass"])
    sibling.wait(timeout=600)
    other = {sibling.pid: {"base_url": "/user/someone-else/", "port": 8888}}
    ours = {**other, os.getpid(): {"base_url": "/user/ada/"}}
    # Without a Jupyter server above the kernel (a plain Python process, "alone"): the direct address.
    url, (under_ours, alone) = _urls_under((tmp_path / "runtime", ours), (tmp_path / "alone", other))
    port = _web_port(url)
    assert under_ours == f"/user/ada/proxy/127.0.0.1:{port}/static/"
    assert alone == url


@pytest.mark.slow  # it starts a Jupyter server: 5-11 s on the shared machine
def test_page_and_websocket_work_through_jupyter_server_proxy(view: MeshcatView, tmp_path: Path) -> None:
    """The viewer page opens its websocket beside itself, so both work under jupyter-server-proxy's path, here
    on a server with a JupyterHub user's prefix."""
    token = secrets.token_hex(16)
    env = dict(os.environ, HOME=str(tmp_path), JUPYTER_RUNTIME_DIR=str(tmp_path / "runtime"))
    args = [sys.executable, "-m", "jupyter", "server", "--no-browser", "--ip=127.0.0.1", "--port=0",
            f"--IdentityProvider.token={token}", "--allow-root", f"--ServerApp.root_dir={tmp_path}",
            "--ServerApp.base_url=/user/ada/"]  # fmt: skip
    with (tmp_path / "server.log").open("wb") as log:
        server = subprocess.Popen(args, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 300.0  # a hang guard: the server answers within seconds when idle
        info: list[Path] = []
        while not info:
            assert server.poll() is None and time.monotonic() < deadline, (tmp_path / "server.log").read_text()
            info = list((tmp_path / "runtime").glob(f"jpserver-{server.pid}.json"))
            time.sleep(0.2)
        base = json.loads(info[0].read_text())["url"].rstrip("/")
        assert base.endswith("/user/ada")
        port = _web_port(view.url)
        proxied = f"{base}/proxy/127.0.0.1:{port}"
        auth = {"Authorization": f"token {token}"}
        with urllib.request.urlopen(urllib.request.Request(f"{proxied}/static/", headers=auth), timeout=30) as page:
            html = page.read().decode("utf-8")
        assert 'viewer.connect(new URL("..", location.href)' in html and 'src="main.min.js"' in html
        # The page's websocket address for this location: the proxied meshcat root, which sends the scene.
        ws = websocket.create_connection(
            proxied.replace("http", "ws", 1) + "/", header=[f"Authorization: token {token}"], origin=base, timeout=30
        )
        try:
            assert len(ws.recv()) > 0
        finally:
            ws.close()
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(timeout=60)


# --------------------------------------------------------------------------------------------------
# Scene contents
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("shape", OBJECT_SHAPES)
def test_static_scene_and_show(shape: str) -> None:
    with MeshcatView(WORLD, SYSTEM, N_LINKS, object_shape=shape) as v:
        v.show(_frame())
        paths = {c["path"] for c in _commands(v.static_html())}
    expected = {
        "/meshcat/arena/floor",
        *(f"/meshcat/arena/walls/{w}" for w in ("north", "south", "east", "west")),
        *(f"/meshcat/obstacles/{i:03d}" for i in range(len(WORLD.obstacles))),
        "/meshcat/robot/body",
        "/meshcat/robot",
        "/meshcat/object/body",
        "/meshcat/object",
        *(f"/meshcat/tail/link_{i}" for i in range(N_LINKS)),
        *(f"/meshcat/tail/link_{i}/body" for i in range(N_LINKS)),
    }
    assert expected <= paths, sorted(expected - paths)


def test_show_places_nodes_at_frame_poses(view: MeshcatView) -> None:
    frame = _frame(shift=0.25)
    view.show(frame)
    commands = _commands(view.static_html())
    transforms = {c["path"]: np.array(c["matrix"]).reshape(4, 4).T for c in commands if c["type"] == "set_transform"}
    robot = transforms["/meshcat/robot"]
    np.testing.assert_allclose(robot[:3, 3], [frame.robot[0], frame.robot[1], 0.0], atol=1e-6)
    np.testing.assert_allclose(math.atan2(robot[1, 0], robot[0, 0]), frame.robot[2], atol=1e-6)
    np.testing.assert_allclose(transforms["/meshcat/tail/link_5"][:2, 3], frame.links[5, :2], atol=1e-6)
    body = transforms["/meshcat/robot/body"]  # the box rests on the floor
    assert body[2, 3] == pytest.approx(0.5 * 0.08)


def test_animate_and_export_html(view: MeshcatView, tmp_path: Path) -> None:
    frames = [_frame(t=0.5 * k, shift=0.1 * k) for k in range(5)]  # 2 s
    n = view.animate(frames, fps=10)
    assert n == 21
    out = view.export_html(tmp_path / "run.html")
    assert out == tmp_path / "run.html"
    html = out.read_text(encoding="utf-8")
    assert out.stat().st_size > 100_000
    assert "meshcat" in html.lower() and "<script" in html
    assert 'src="http' not in html  # self-contained: no external scripts
    anims = [c for c in _commands(html) if c["type"] == "set_animation"]
    assert len(anims) == 1
    clips = {a["path"]: a["clip"] for a in anims[0]["animations"]}
    assert {"/meshcat/robot", "/meshcat/object", "/meshcat/tail/link_0"} <= set(clips)
    robot = clips["/meshcat/robot"]
    assert robot["fps"] == 10
    track = {t["name"]: t["keys"] for t in robot["tracks"]}[".position"]
    assert len(track) == n
    np.testing.assert_allclose(track[5]["value"][0], -0.2 + 0.1, atol=1e-9)  # t = 0.5 s: 2nd frame


def _last_transforms(html: str) -> dict[str, np.ndarray]:
    """Each node's last set transform (4x4) in a static page: what the page shows before playing."""
    return {c["path"]: np.array(c["matrix"]).reshape(4, 4).T for c in _commands(html) if c["type"] == "set_transform"}


def test_a_paused_animation_shows_where_the_run_ended(view: MeshcatView) -> None:
    frames = [_frame(t=0.5 * k, shift=0.1 * k) for k in range(5)]
    view.animate(frames, fps=10, play=False)
    shown = _last_transforms(view.static_html())
    np.testing.assert_allclose(shown["/meshcat/robot"][:2, 3], frames[-1].robot[:2], atol=1e-9)


def _camera(html: str) -> tuple[np.ndarray, list[float], float]:
    """The scene shift (x, y), and the camera's last position and field of view, in a static page."""
    props = {(c["path"], c["property"]): c["value"] for c in _commands(html) if c["type"] == "set_property"}
    camera = "/Cameras/default/rotated/<object>"
    return _last_transforms(html)["/meshcat"][:2, 3], props[(camera, "position")], props[(camera, "fov")]


def test_the_camera_frames_the_arena_then_the_run(view: MeshcatView) -> None:
    shift, position, fov = _camera(view.static_html())
    np.testing.assert_allclose(shift, [0.0, 0.0], atol=1e-12)  # the arena is centred on the origin
    arena_distance = math.hypot(position[1], position[2])
    assert fov == pytest.approx(math.degrees(mv.CAMERA_FOV))
    assert math.atan2(position[1], position[2]) == pytest.approx(mv.CAMERA_ELEVATION)  # y is up, z is -y
    poses = _run((0.2, -0.3), (0.3, -0.2), k=9)
    frames = [Frame(0.5 * k, p[0], np.repeat(p[1:2], N_LINKS, axis=0), p[-1]) for k, p in enumerate(poses)]
    view.animate(frames, fps=10)
    shift, position, _ = _camera(view.static_html())
    box = np.array(MeshcatView._run_box(np.stack([np.vstack([f.robot, f.links, f.obj]) for f in frames])))
    np.testing.assert_allclose(-shift, 0.5 * (box[:2] + box[2:]), atol=1e-9)
    assert math.hypot(position[1], position[2]) < 0.9 * arena_distance  # closer: the run is smaller
    # Every corner of the run's box (and the margin) is inside the field of view of a 2:1 view.
    e, t = mv.CAMERA_ELEVATION, math.tan(0.5 * mv.CAMERA_FOV)
    d = math.hypot(position[1], position[2])
    hw, hh = 0.5 * (box[2:] - box[:2]) + mv.CAMERA_MARGIN
    for y in (-hh, hh):
        depth = d + y * math.cos(e)
        assert abs(y * math.sin(e)) <= t * depth + 1e-9 and hw <= 2.0 * t * depth + 1e-9


def _run(robot_end: tuple[float, float], obj_end: tuple[float, float], k: int = 41) -> np.ndarray:
    """Poses (k, 3, 3) of a run: the robot and the object go from (-1, 1) straight to their end points."""
    s = np.linspace(0.0, 1.0, k)[:, None]
    robot = (1 - s) * np.array([-1.0, 1.0]) + s * np.array(robot_end)
    obj = (1 - s) * np.array([-1.0, 1.0]) + s * np.array(obj_end)
    link = 0.5 * (robot + obj)
    return np.stack([np.column_stack([p, np.zeros(k)]) for p in (robot, link, obj)], axis=1)


@pytest.mark.parametrize(
    ("robot_end", "obj_end"),
    [
        ((1.0, -1.0), (1.1, -0.9)),
        ((-0.9, 0.9), (-1.0, 1.0)),
        ((0.0, 0.0), (0.1, 0.0)),
        ((1.0, -1.0), (-1.0, 1.5)),
        ((2.2, -1.9), (2.3, -1.8)),  # a run over most of the arena: the box is CAMERA_MOST_HALF each way
    ],
)
def test_the_run_box_keeps_the_end_in_the_middle(robot_end: tuple[float, float], obj_end: tuple[float, float]) -> None:
    """The box is the run's 5-95 % range in size (at most CAMERA_MOST_HALF each way, unless the run's ends
    lie further apart), moved only as far as it takes to put the robot and the object where the run ends
    within CAMERA_END_OFFSET of its half-size from its centre."""
    poses = _run(robot_end, obj_end)
    box = np.array(MeshcatView._run_box(poses))
    centre, half = 0.5 * (box[:2] + box[2:]), 0.5 * (box[2:] - box[:2])
    xy = poses[..., :2].reshape(-1, 2)
    lo, hi = np.percentile(xy, 5, axis=0), np.percentile(xy, 95, axis=0)
    apart = np.abs(np.subtract(robot_end, obj_end))
    spent = np.minimum(0.5 * (hi - lo), mv.CAMERA_MOST_HALF)
    np.testing.assert_allclose(half, np.maximum(spent, apart / (2 * mv.CAMERA_END_OFFSET)))
    for end in (robot_end, obj_end):
        assert np.all(np.abs(np.subtract(end, centre)) <= mv.CAMERA_END_OFFSET * half + 1e-12), (end, centre, half)
    # Moved no further than it takes: on each axis, it is the run's centre, or an end point is at the limit.
    for axis in range(2):
        if abs(centre[axis] - 0.5 * (lo[axis] + hi[axis])) > 1e-12:
            offsets = [abs(end[axis] - centre[axis]) for end in (robot_end, obj_end)]
            assert max(offsets) == pytest.approx(mv.CAMERA_END_OFFSET * half[axis]), (axis, offsets, half)


@pytest.mark.parametrize(
    ("box", "message"),
    [
        ((0.0, 0.0, 1.0), "xmin, ymin, xmax, ymax"),
        ((1.0, 0.0, 0.0, 1.0), "xmin <= xmax"),
        ((0, 0, math.nan, 1), "finite"),
    ],
)
def test_bad_camera_boxes_raise(view: MeshcatView, box: tuple[float, ...], message: str) -> None:
    with pytest.raises(GeometryError, match=message):
        view.look_at(box)


def test_resampling_interpolates_angles_the_short_way() -> None:
    times = np.array([0.0, 1.0])
    poses = np.zeros((2, 1, 3))
    poses[:, 0, 2] = [3.1, -3.1]  # 0.083 rad apart across +-pi
    out = MeshcatView._resample(times, poses, fps=2.0)
    assert out.shape == (3, 1, 3)
    assert abs(math.cos(out[1, 0, 2]) + 1.0) < 1e-2  # midpoint near pi, not 0


def test_triangulation_and_prism_of_a_nonconvex_polygon() -> None:
    outline = object_outline("star", 0.075)
    tris = mv._triangulate(outline)
    assert len(tris) == len(outline) - 2
    a, b, c = (outline[tris[:, k]] for k in range(3))
    areas = 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))
    assert np.all(areas > 0)
    assert areas.sum() == pytest.approx(abs(polygon_area(outline)))
    prism = mv._prism(outline[::-1], 0.0, 0.1)  # clockwise input works too
    v = prism.vertices.astype(float)[prism.faces]
    volume = np.sum(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2]))) / 6.0
    assert volume == pytest.approx(0.1 * areas.sum(), rel=1e-5)  # closed and outward-facing
    face_normals = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    face_normals /= np.linalg.norm(face_normals, axis=1, keepdims=True)
    np.testing.assert_allclose(prism.normals[prism.faces[:, 0]], face_normals, atol=1e-5)


@pytest.mark.parametrize("shape", ["square", "triangle", "star"])
def test_prism_objects_have_the_cylinder_perimeter(shape: str) -> None:
    outline = object_outline(shape, 0.075)
    perimeter = np.sum(np.linalg.norm(np.roll(outline, -1, axis=0) - outline, axis=1))
    assert perimeter == pytest.approx(2 * math.pi * 0.075)
    np.testing.assert_allclose(outline.mean(axis=0), 0.0, atol=1e-12)


# --------------------------------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"robot": [0.0, 0.0]}, r"Frame\.robot must have shape \(3,\).*got shape \(2,\)"),
        ({"links": np.zeros((4, 2))}, r"Frame\.links must have shape \(n, 3\).*got shape \(4, 2\)"),
        ({"links": np.zeros((0, 3))}, r"Frame\.links must hold at least one pose"),
        ({"obj": [0.0, np.nan, 0.0]}, r"Frame\.obj must be finite.*index \(1,\)"),
        ({"obj": "abc"}, r"Frame\.obj must be a numeric array"),
        ({"t": math.inf}, r"Frame\.t must be a finite number of seconds"),
        ({"t": "1"}, r"Frame\.t must be a finite number of seconds"),
    ],
)
def test_bad_frames_raise_geometry_error(kwargs: dict[str, Any], message: str) -> None:
    args: dict[str, Any] = {"t": 0.0, "robot": [0.0, 0.0, 0.0], "links": np.zeros((3, 3)), "obj": [1.0, 1.0, 0.0]}
    args.update(kwargs)
    with pytest.raises(GeometryError, match=message):
        Frame(**args)


def test_frames_are_read_only_copies() -> None:
    robot = np.array([0.0, 0.0, 0.0])
    f = Frame(0.0, robot, np.zeros((2, 3)), np.zeros(3))
    robot[0] = 5.0
    assert f.robot[0] == 0.0 and not f.robot.flags.writeable


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"object_shape": "hexagon"}, r"unknown object_shape 'hexagon'; allowed: cylinder, square, triangle, star"),
        ({"n_links": 0}, r"n_links must be an integer >= 1"),
        ({"n_links": 2.5}, r"n_links must be an integer >= 1"),
        ({"robot_size": (0.2, 0.1)}, r"robot_size must be \(length, width, height\)"),
        ({"robot_size": (0.2, -0.1, 0.1)}, r"robot_size\[1\] \(width\) must be a finite number > 0"),
        ({"world": "arena"}, r"world must be a tailkit.world.World"),
    ],
)
def test_bad_view_arguments_raise_before_starting_a_server(kwargs: dict[str, Any], message: str) -> None:
    args: dict[str, Any] = {"world": World.paper(), "system": SYSTEM, "n_links": N_LINKS}
    args.update(kwargs)
    with pytest.raises(GeometryError, match=message):
        MeshcatView(**args)
    assert not _servers()


def test_frames_that_do_not_fit_the_view_raise(view: MeshcatView) -> None:
    with pytest.raises(GeometryError, match=r"frame\.links has 4 links but this view was made with n_links=6"):
        view.show(_frame(n=4))
    with pytest.raises(GeometryError, match=r"frame must be a tailkit.viz.meshcat_view.Frame"):
        view.show([0.0, 0.0, 0.0])  # type: ignore[arg-type]
    with pytest.raises(GeometryError, match=r"frames\[1\]\.links has 2 links"):
        view.animate([_frame(0.0), _frame(1.0, n=2)])
    with pytest.raises(GeometryError, match=r"frame times must increase strictly; frames\[2\]\.t = 1 s"):
        view.animate([_frame(0.0), _frame(1.0), _frame(1.0)])
    with pytest.raises(GeometryError, match=r"at least one Frame"):
        view.animate([])
    with pytest.raises(GeometryError, match=r"fps must be a finite number > 0"):
        view.animate([_frame(0.0)], fps=0)


def test_using_a_closed_view_raises_a_clear_error(tmp_path: Path) -> None:
    v = MeshcatView(World.paper(), SYSTEM, N_LINKS)
    v.close()
    calls = [
        lambda: v.show(_frame()),
        lambda: v.animate([_frame()]),
        lambda: v.export_html(tmp_path / "x.html"),
        lambda: v.url,
        lambda: v.__enter__(),
    ]
    for call in calls:
        with pytest.raises(ViewerClosedError, match=r"MeshcatView is closed .*make a new MeshcatView"):
            call()
    assert not (tmp_path / "x.html").exists()
    assert "closed" in repr(v)


# --------------------------------------------------------------------------------------------------
# Simulated runs: the live listener, recorded trajectories and their replay
# --------------------------------------------------------------------------------------------------


def _sim_robot(**kwargs: Any) -> Any:
    """A simulated robot (perfect tracker) in the open arena, the object at the origin."""
    from tailkit.sim.robot import SimulatedRobot, simulated_primitive_set

    return SimulatedRobot(
        World.paper(),
        (0.0, 0.0, 0.0),
        (-0.8, 0.3, 0.0),
        np.random.default_rng(0),
        simulated_primitive_set(),
        tracker_error=0.0,
        heading_error=0.0,
        **kwargs,
    )


def _counting_show(view: MeshcatView, monkeypatch: pytest.MonkeyPatch) -> list[Frame]:
    """Record every frame the view is asked to show (and still show it)."""
    shown: list[Frame] = []
    show = view.show

    def recording(frame: Frame) -> None:
        shown.append(frame)
        show(frame)

    monkeypatch.setattr(view, "show", recording)
    return shown


def test_live_view_follows_a_simulated_run_and_replays_it(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    robot = _sim_robot()
    with MeshcatView(World.paper(), robot.primitive_set.system, robot.scene.config.n_links) as v:
        pid = v.server_pid
        shown = _counting_show(v, monkeypatch)
        robot.subscribe(v.live(fps=1000))
        t0 = time.perf_counter()
        robot.execute(Command("U2", 0.3, 1))
        wall = time.perf_counter() - t0
        traj = robot.trajectory
        assert 0 < len(shown) <= min(len(traj), wall * 1000 + 1)
        # Every shown frame is one of the recorded samples, in order, the first sample among them.
        times = list(traj.times)
        assert shown[0].t == times[0]
        idx = [times.index(f.t) for f in shown]
        assert idx == sorted(set(idx))
        k = idx[-1]
        np.testing.assert_array_equal(shown[-1].obj, traj.obj[k])
        np.testing.assert_array_equal(shown[-1].links, traj.links[k])

        frames = mv.trajectory_frames(traj)
        assert len(frames) == len(traj) and all(f.n_links == robot.scene.config.n_links for f in frames)
        t = np.array([f.t for f in frames])
        assert np.all(np.diff(t) > 0)
        np.testing.assert_array_equal(frames[-1].robot, traj.robot[-1])
        n = v.animate(frames, fps=20, play=False)
        assert n == math.floor((t[-1] - t[0]) * 20 + 1e-9) + 1 > 20  # a U2 takes about 4 s
        out = v.export_html(tmp_path / "r.html")
        html = out.read_text(encoding="utf-8")
        assert "<html" in html.lower()
        anims = [c for c in _commands(html) if c["type"] == "set_animation"]
        assert len(anims) == 1
    assert v.closed and pid not in _servers()


def test_live_view_redraws_at_most_fps_times_a_second(monkeypatch: pytest.MonkeyPatch) -> None:
    robot = _sim_robot()
    with MeshcatView(World.paper(), robot.primitive_set.system, robot.scene.config.n_links) as v:
        shown = _counting_show(v, monkeypatch)
        robot.subscribe(v.live(fps=4.0))
        t0 = time.perf_counter()
        robot.execute(Command("U2", -1.0, -1))
        wall = time.perf_counter() - t0
        assert 1 <= len(shown) <= wall * 4.0 + 1
        assert len(shown) < len(robot.trajectory)
        gaps = np.diff([f.t for f in shown])
        assert np.all(gaps > 0)


def test_live_view_paces_simulated_time() -> None:
    robot = _sim_robot()
    seen: list[float] = []
    with MeshcatView(World.paper(), robot.primitive_set.system, robot.scene.config.n_links) as v:
        live = v.live(fps=1e6, speedup=10.0)

        def listener(scene: Any) -> None:
            live(scene)
            seen.append(time.perf_counter())

        robot.subscribe(listener)
        robot.execute(Command("U2", 0.3, 1))
    times = robot.trajectory.times
    # Simulated time runs at most 10 times as fast as wall-clock time (a U2 takes about 4 s simulated).
    assert times[-1] - times[0] > 3.0
    assert seen[-1] - seen[0] >= (times[-1] - times[0]) / 10.0 - 0.01


def test_live_view_of_a_scene_with_other_links_raises(view: MeshcatView) -> None:
    robot = _sim_robot()
    robot.subscribe(view.live())
    with pytest.raises(GeometryError, match=r"has 20 links but this view was made with n_links=6"):
        robot.execute(Command("U2", 0.3, 1))


def test_frame_of_a_scene() -> None:
    robot = _sim_robot()
    f = mv.frame_of(robot.scene)
    assert f.t == robot.scene.time == 0.0
    np.testing.assert_array_equal(f.robot, robot.scene.robot_pose)
    np.testing.assert_array_equal(f.links, robot.scene.link_poses)
    np.testing.assert_array_equal(f.obj, robot.scene.object_pose)


@pytest.mark.parametrize(("kwargs", "message"), [({"fps": 0}, "fps must be"), ({"speedup": -1.0}, "speedup must be")])
def test_bad_live_settings_raise(view: MeshcatView, kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(GeometryError, match=message):
        view.live(**kwargs)


def test_an_empty_trajectory_has_no_frames() -> None:
    from tailkit.errors import TailkitError

    with pytest.raises(TailkitError, match="holds no samples"):
        mv.trajectory_frames(_sim_robot().trajectory)
