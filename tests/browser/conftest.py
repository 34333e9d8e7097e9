"""JupyterLab in a real browser: a private JupyterLab server and Debian's chromium driven by Playwright.

The recipe is in ``../shared/notes/browser-testing.md``. The server runs on 127.0.0.1 with a random token,
a fresh HOME (settings, runtime and IPython folders) and a scratch copy of the notebooks, since JupyterLab
autosaves outputs. The browser is the system chromium (Playwright's own browser download is not used); a
second one, as on another machine, runs in a network namespace of its own and reaches JupyterLab only through
a port forwarded into it (:class:`ForwardedPort`).
Every server, kernel and browser process these fixtures start is stopped afterwards, and a test fails if
one is left behind. Without chromium or the playwright package the tests skip and say why.
"""

from __future__ import annotations

import ctypes
import fcntl
import json
import os
import queue
import re
import secrets
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import psutil
import pytest

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",  # CI runs as root
    "--disable-gpu",  # WebGL through SwiftShader (Playwright's default --enable-unsafe-swiftshader)
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
# Hang guards, not speed tests (each wait ends as soon as the server answers): a loaded machine may take
# minutes where an idle one takes seconds.
SERVER_START = 300.0  # s for JupyterLab to answer /api/status
KERNEL_STOP = 60.0  # s for the server to stop its kernels when asked to exit
#: Free ports found are only free when asked; another process may take one before JupyterLab binds it.
PORT_ATTEMPTS = 5
PAGE_WAIT = 300_000  # ms for a notebook's kernel to be ready (a hang guard, like SERVER_START)
RUN_WAIT = 900.0  # s for cells to finish running (a hang guard: the fast mode takes seconds to a minute idle)
# JupyterLab's own notices are not the notebooks' errors: none is expected, but these name the known
# harmless ones of a headless browser with no network.
IGNORED_CONSOLE = (re.compile(r"Failed to load resource: net::ERR_(INTERNET_DISCONNECTED|NAME_NOT_RESOLVED)"),)

USER_SETTINGS = {
    # No news or update toast over the page.
    "apputils-extension/notification.jupyterlab-settings": {"fetchNews": "false", "checkForUpdates": False},
    # Every cell stays in the DOM (no virtual scrolling), and cells record their run times.
    "notebook-extension/tracker.jupyterlab-settings": {"windowingMode": "none", "recordTiming": True},
}


def _require_browser() -> str:
    if CHROMIUM is None:
        pytest.skip("browser tests need Debian's chromium (apt-get install -y chromium); none on PATH")
    try:
        import playwright.sync_api  # noqa: F401  (test extra)
    except ImportError:
        pytest.skip("browser tests need the playwright package (pip install playwright); not installed")
    return CHROMIUM


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _descendants(pid: int) -> list[psutil.Process]:
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def _alive(procs: list[psutil.Process]) -> list[psutil.Process]:
    out = []
    for p in procs:
        try:
            if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                out.append(p)
        except psutil.NoSuchProcess:
            continue
    return out


def _kill_all(procs: list[psutil.Process]) -> None:
    for p in procs:
        try:
            p.kill()
        except psutil.NoSuchProcess:
            continue
    psutil.wait_procs(procs, timeout=10)


class JupyterLab:
    """A JupyterLab server on 127.0.0.1 serving a scratch copy of the repository's notebooks."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.port = _free_port()
        self.token = secrets.token_hex(16)
        self.url = f"http://127.0.0.1:{self.port}"
        self.log = folder / "jupyterlab.log"
        shutil.copytree(ROOT / "notebooks", folder / "notebooks", ignore=shutil.ignore_patterns(".*"))
        home = folder / "home"
        self.tmp = folder / "tmp"
        self.tmp.mkdir()
        env = dict(os.environ)
        env.update(
            HOME=str(home),
            JUPYTER_CONFIG_DIR=str(home / ".jupyter"),
            JUPYTER_DATA_DIR=str(home / ".local/share/jupyter"),
            JUPYTER_RUNTIME_DIR=str(home / ".local/share/jupyter/runtime"),
            IPYTHONDIR=str(home / ".ipython"),
            MPLCONFIGDIR=str(home / ".config/matplotlib"),
            # The kernel imports this checkout of tailkit, in the test mode (small workloads).
            PYTHONPATH=os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH", "")) if p),
            TAILKIT_FAST="1",
            # The kernels' temporary files go here, so that the test can check none is left behind.
            TMPDIR=str(self.tmp),
        )
        env.pop("MPLBACKEND", None)  # the notebooks choose the inline backend themselves
        settings = home / ".jupyter/lab/user-settings/@jupyterlab"
        for name, value in USER_SETTINGS.items():
            (settings / name).parent.mkdir(parents=True, exist_ok=True)
            (settings / name).write_text(json.dumps(value))
        args = [
            sys.executable, "-m", "jupyter", "lab", "--no-browser", "--ip=127.0.0.1", f"--port={self.port}",
            "--ServerApp.port_retries=0", f"--IdentityProvider.token={self.token}", "--allow-root",
            "--LabApp.extension_manager=readonly", f"--ServerApp.root_dir={folder}", "--LabApp.news_url=None",
            "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate", "--LabApp.expose_app_in_browser=True",
        ]  # fmt: skip
        for attempt in range(PORT_ATTEMPTS):
            with self.log.open("wb") as log:
                # Its own session, so that stopping it reaches every process it started.
                self.proc = subprocess.Popen(
                    args, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
                )
            if self._wait_ready(last=attempt == PORT_ATTEMPTS - 1):
                return
            # The port was taken between finding it free and binding it: try another.
            self.port = _free_port()
            self.url = f"http://127.0.0.1:{self.port}"
            args = [f"--port={self.port}" if a.startswith("--port=") else a for a in args]

    def api(self, method: str, path: str) -> Any:
        req = urllib.request.Request(f"{self.url}/api/{path}", method=method)
        req.add_header("Authorization", f"token {self.token}")
        with urllib.request.urlopen(req, timeout=10) as resp:
            body = resp.read()
        return json.loads(body) if body else None

    def _wait_ready(self, last: bool = True) -> bool:
        """True once the server answers; False if it exited because its port was taken (unless ``last``)."""
        deadline = time.monotonic() + SERVER_START
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                log = self.log.read_text()
                if not last and "is not available" in log:
                    return False
                raise RuntimeError(f"JupyterLab exited with code {self.proc.returncode}:\n{log}")
            try:
                self.api("GET", "status")
                return True
            except (urllib.error.URLError, ConnectionError, TimeoutError):
                time.sleep(0.25)
        self.stop()
        raise RuntimeError(f"JupyterLab did not answer within {SERVER_START:g} s:\n{self.log.read_text()}")

    def stop_kernels(self) -> None:
        for session in self.api("GET", "sessions"):
            self.api("DELETE", f"sessions/{session['id']}")

    def stop(self) -> list[int]:
        """Stop the server and its kernels; return the pids that had to be killed (none if all went well)."""
        started = [psutil.Process(self.proc.pid), *_descendants(self.proc.pid)]
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)  # the server shuts its kernels down on SIGTERM
            try:
                self.proc.wait(timeout=KERNEL_STOP)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=10)
        _, alive = psutil.wait_procs(_alive(started), timeout=5)
        leaked = _alive(alive)
        _kill_all(leaked)
        return [p.pid for p in leaked]


@pytest.fixture(scope="session")
def chromium() -> str:
    return _require_browser()


@pytest.fixture(scope="module")  # torn down with the browser tests, before other tests start kernels
def scratch() -> Iterator[Path]:
    folder = Path(tempfile.mkdtemp(prefix="tailkit-browser-"))
    yield folder
    shutil.rmtree(folder, ignore_errors=True)


@pytest.fixture(scope="module")  # torn down with the browser tests, before other tests start kernels
def lab(chromium: str, scratch: Path) -> Iterator[JupyterLab]:
    server = JupyterLab(scratch)
    try:
        yield server
    finally:
        leaked = server.stop()
    assert not leaked, f"JupyterLab left processes behind: {leaked}"
    left = sorted(p.name for p in server.tmp.iterdir())
    assert not left, f"the notebooks left temporary files or folders behind: {left}"


@pytest.fixture(scope="module")  # torn down with the browser tests, before other tests start kernels
def playwright(chromium: str) -> Iterator[Any]:
    """Playwright, checked afterwards for browser processes left behind (its driver and every chromium)."""
    from playwright.sync_api import sync_playwright

    before = _descendants(os.getpid())
    pw = sync_playwright().start()
    try:
        yield pw
    finally:
        pw.stop()
    # New processes, leaving out those that processes started before the browser (a server) made since.
    theirs = {p.pid for p in before} | {d.pid for p in before for d in _descendants(p.pid)}
    started = [p for p in _descendants(os.getpid()) if p.pid not in theirs]  # a child may exit meanwhile
    _, alive = psutil.wait_procs(_alive(started), timeout=10)
    leaked = _alive(alive)
    _kill_all(leaked)
    assert not leaked, f"the browser left processes behind: {[(p.pid, p.name()) for p in leaked]}"


def _launch(pw: Any, profile: Path, executable: str) -> Any:
    return pw.chromium.launch_persistent_context(
        str(profile), executable_path=executable, headless=True, args=CHROMIUM_ARGS,
        viewport={"width": 1400, "height": 1000},
    )  # fmt: skip


@pytest.fixture(scope="module")  # torn down with the browser tests, before other tests start kernels
def browser(playwright: Any, chromium: str, scratch: Path) -> Iterator[Any]:
    """A headless chromium (persistent profile in the scratch folder) on the kernel's machine."""
    context = _launch(playwright, scratch / "chromium-profile", chromium)
    try:
        yield context
    finally:
        context.close()


# --------------------------------------------------------------------------------------------------
# A browser on "another machine": its own network namespace, JupyterLab's port forwarded into it
# --------------------------------------------------------------------------------------------------

_LIBC = ctypes.CDLL(None, use_errno=True)
_CLONE_NEWNET = 0x40000000
_SIOCGIFFLAGS, _SIOCSIFFLAGS, _IFF_UP = 0x8913, 0x8914, 0x1
_RELAY_CHUNK = 1 << 16


class ForwardedPort:
    """JupyterLab's port forwarded into a network namespace of its own, as an SSH tunnel forwards it.

    A thread moves itself into a new network namespace (nothing in it but its loopback, brought up), listens
    on 127.0.0.1 there and hands each connection to a thread outside, which connects to JupyterLab and relays
    bytes both ways. A browser started in that namespace (:attr:`netns`) reaches JupyterLab at :attr:`url`
    and nothing else of this machine: not the kernel's 127.0.0.1 servers. No process is started.
    """

    def __init__(self, target_port: int) -> None:
        self.target_port = target_port
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._dial: queue.Queue[socket.socket | None] = queue.Queue()
        self._sockets: list[socket.socket] = []
        self._lock = threading.Lock()
        self.error: str | None = None
        self.port = 0
        self.netns = ""
        self._listener = threading.Thread(target=self._listen, name="netns-listener", daemon=True)
        self._dialer = threading.Thread(target=self._connect, name="netns-dialer", daemon=True)
        self._dialer.start()
        self._listener.start()
        self._ready.wait(30)
        if self.error is not None or not self.port:
            self.close()
            pytest.skip(f"cannot make a network namespace for the remote browser: {self.error or 'timed out'}")

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def _keep(self, sock: socket.socket) -> socket.socket:
        with self._lock:
            self._sockets.append(sock)
        return sock

    def _listen(self) -> None:
        try:
            if _LIBC.unshare(_CLONE_NEWNET) != 0:  # this thread only: the test process keeps its network
                raise OSError(ctypes.get_errno(), os.strerror(ctypes.get_errno()))
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                name = struct.pack("16sh", b"lo", 0)
                flags = struct.unpack("16sh", fcntl.ioctl(s, _SIOCGIFFLAGS, name))[1]
                fcntl.ioctl(s, _SIOCSIFFLAGS, struct.pack("16sh", b"lo", flags | _IFF_UP))
            server = self._keep(socket.create_server(("127.0.0.1", 0)))
            server.settimeout(0.2)
            self.port = server.getsockname()[1]
            self.netns = f"/proc/{os.getpid()}/task/{threading.get_native_id()}/ns/net"
        except OSError as exc:
            self.error = str(exc)
            return
        finally:
            self._ready.set()
        while not self._stop.is_set():  # the namespace lives as long as this thread (and the browser in it)
            try:
                conn, _ = server.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            self._dial.put(self._keep(conn))

    def _connect(self) -> None:
        while (conn := self._dial.get()) is not None:  # sockets made here are outside the namespace
            try:
                upstream = self._keep(socket.create_connection(("127.0.0.1", self.target_port), timeout=10))
                upstream.settimeout(None)
            except OSError:
                conn.close()
                continue
            for a, b in ((conn, upstream), (upstream, conn)):
                threading.Thread(target=self._relay, args=(a, b), daemon=True).start()

    @staticmethod
    def _relay(src: socket.socket, dst: socket.socket) -> None:
        try:
            while data := src.recv(_RELAY_CHUNK):
                dst.sendall(data)
            dst.shutdown(socket.SHUT_WR)
        except OSError:
            for sock in (src, dst):
                sock.close()

    def close(self) -> None:
        self._stop.set()
        self._dial.put(None)
        self._listener.join(10)
        self._dialer.join(10)
        with self._lock:
            for sock in self._sockets:
                sock.close()


@pytest.fixture(scope="module")
def remote_browser(playwright: Any, chromium: str, lab: JupyterLab, scratch: Path) -> Iterator[tuple[Any, str]]:
    """A headless chromium as on another machine: in its own network namespace, reaching JupyterLab only
    through a forwarded port. Yields the browser and the address it has for JupyterLab."""
    if shutil.which("nsenter") is None:
        pytest.skip("the remote browser needs nsenter (util-linux) to start chromium in its network namespace")
    forward = ForwardedPort(lab.port)
    try:
        launcher = scratch / "chromium-in-netns"
        launcher.write_text(f'#!/bin/sh\nexec nsenter --net={forward.netns} -- {chromium} "$@"\n')
        launcher.chmod(0o700)
        context = _launch(playwright, scratch / "chromium-remote-profile", str(launcher))
        try:
            yield context, forward.url
        finally:
            context.close()
    finally:
        forward.close()


# --------------------------------------------------------------------------------------------------
# A notebook open in the browser
# --------------------------------------------------------------------------------------------------

_OUTPUTS_JS = """() => {
    const cells = window.jupyterapp.shell.currentWidget.content.model.cells;
    const out = [];
    for (let i = 0; i < cells.length; i++) {
        const c = cells.get(i);
        out.push(c.type === 'code' ? c.outputs.toJSON() : []);
    }
    return out;
}"""

_KERNEL_READY_JS = """() => {
    const panel = window.jupyterapp.shell.currentWidget;
    const kernel = panel && panel.sessionContext && panel.sessionContext.session
        && panel.sessionContext.session.kernel;
    return !!kernel && kernel.connectionStatus === 'connected' && kernel.status === 'idle';
}"""

# Per cell: its execution count, null for markdown, false for a code cell that has not run.
_COUNTS_JS = """() => {
    const cells = window.jupyterapp.shell.currentWidget.content.model.cells;
    const out = [];
    for (let i = 0; i < cells.length; i++) {
        const c = cells.get(i);
        out.push(c.type === 'code' ? (c.executionCount || false) : null);
    }
    return out;
}"""

_EXECUTE_JS = """async (code) => {
    const kernel = window.jupyterapp.shell.currentWidget.sessionContext.session.kernel;
    const future = kernel.requestExecute({code: code, silent: false, store_history: false});
    let text = '';
    future.onIOPub = (msg) => {
        const t = msg.header.msg_type;
        if (t === 'stream') text += msg.content.text;
        if (t === 'error') text += 'ERROR ' + msg.content.ename + ': ' + msg.content.evalue;
    };
    await future.done;
    return text;
}"""

# Redraws: an <img> added to the page (an inline plot redrawn by ipywidgets.interactive), or an image
# painted onto a visible canvas (an ipympl figure updated in place, as tailkit.viz.live does; ipympl
# decodes into an offscreen canvas and copies that onto the page), each with its time;
# and the time of the last key press, so a test can measure key press to redrawn plot.
_WATCH_IMAGES_JS = """() => {
    window.__redraws = 0;
    window.__redrawAt = 0;
    window.__keyAt = 0;
    const drawn = () => { window.__redraws++; window.__redrawAt = performance.now(); };
    document.addEventListener('keydown', () => { window.__keyAt = performance.now(); }, true);
    new MutationObserver((records) => {
        for (const r of records) for (const n of r.addedNodes)
            if (n.nodeType === 1 && (n.tagName === 'IMG' || n.querySelector('img'))) drawn();
    }).observe(document.body, {childList: true, subtree: true});
    const drawImage = CanvasRenderingContext2D.prototype.drawImage;
    CanvasRenderingContext2D.prototype.drawImage = function (image, ...rest) {
        const out = drawImage.call(this, image, ...rest);
        if (this.canvas.isConnected && this.canvas.closest('.jupyter-matplotlib')) drawn();
        return out;
    };
}"""


class Notebook:
    """One notebook open in its own JupyterLab workspace, with its console errors collected."""

    def __init__(self, context: Any, lab: JupyterLab, path: str, workspace: str, url: str | None = None) -> None:
        self.lab = lab
        self.path = path
        self.url = url or lab.url  # JupyterLab's address as this browser reaches it
        self.page = context.new_page()
        self.console_errors: list[str] = []
        self.page.on("console", self._on_console)
        self.page.on("pageerror", lambda exc: self.console_errors.append(f"page error: {exc}"))
        self.page.goto(f"{self.url}/lab/workspaces/{workspace}/tree/{path}?token={lab.token}")
        self.page.wait_for_selector(".jp-Notebook-ExecutionIndicator[data-status='idle']", timeout=PAGE_WAIT)
        self.page.wait_for_function(_KERNEL_READY_JS, timeout=PAGE_WAIT)  # cells run before this are lost
        self.page.evaluate(_WATCH_IMAGES_JS)

    def _on_console(self, msg: Any) -> None:
        if msg.type == "error" and not any(p.search(msg.text) for p in IGNORED_CONSOLE):
            self.console_errors.append(f"console error: {msg.text}")

    # ----- running ----------------------------------------------------------------------------------

    def command(self, name: str) -> None:
        self.page.evaluate("(name) => window.jupyterapp.commands.execute(name)", name)

    def busy(self) -> bool:
        """Whether a cell is queued or running, or the kernel is busy."""
        return bool(
            self.page.evaluate(
                """() => {
                const prompts = [...document.querySelectorAll('.jp-InputPrompt')].map(p => p.textContent);
                const ind = document.querySelector('.jp-Notebook-ExecutionIndicator');
                return prompts.some(t => t.includes('[*]')) || !ind || ind.dataset.status !== 'idle';
            }"""
            )
        )

    def wait_idle(self, timeout: float = RUN_WAIT) -> None:
        """Wait until no cell is queued or running and the kernel stayed idle for three polls."""
        deadline = time.monotonic() + timeout
        quiet = 0
        while quiet < 3:
            if time.monotonic() > deadline:
                raise AssertionError(f"{self.path} still running after {timeout:g} s")
            quiet = 0 if self.busy() else quiet + 1
            time.sleep(0.2)

    def run_all(self, timeout: float = RUN_WAIT) -> None:
        self.command("notebook:run-all-cells")
        time.sleep(0.5)
        self.wait_idle(timeout)

    def run_cell_by_cell(self, timeout: float = RUN_WAIT, pause: float = 0.5) -> int:
        """Run the cells one at a time with Shift+Enter, as a student does; returns how many ran.

        Each cell's output (a widget, say) is in the browser before the next cell is run.
        """
        active = "() => window.jupyterapp.shell.currentWidget.content.activeCellIndex"
        n = self.page.locator(".jp-Notebook .jp-Cell").count()
        self.page.locator(".jp-Notebook .jp-Cell .jp-InputPrompt").first.click()  # select cell 0
        self.page.keyboard.press("Escape")  # command mode
        for i in range(n):
            assert self.page.evaluate(active) == i, f"cell {i} is not the selected cell"
            self.page.keyboard.press("Shift+Enter")
            time.sleep(pause)
            self.wait_idle(timeout)
        # (Shift+Enter on the last cell adds an empty one below it.)
        unrun = [i for i, c in enumerate(self.page.evaluate(_COUNTS_JS)[:n]) if c is False]
        assert not unrun, f"{self.path}: cells {unrun} did not run"
        return n

    def run_cells(self, last: int, timeout: float = RUN_WAIT) -> None:
        """Run cells 0 to ``last`` in order (Shift+Enter from the first), waiting for the kernel at the end."""
        self.page.locator(".jp-Notebook .jp-Cell .jp-InputPrompt").first.click()
        self.page.keyboard.press("Escape")
        for _ in range(last + 1):
            self.page.keyboard.press("Shift+Enter")
        time.sleep(0.5)
        self.wait_idle(timeout)
        unrun = [i for i, c in enumerate(self.page.evaluate(_COUNTS_JS)[: last + 1]) if c is False]
        assert not unrun, f"{self.path}: cells {unrun} did not run"

    def execute(self, code: str) -> str:
        """Run ``code`` in the notebook's kernel (not as a cell) and return what it printed."""
        return str(self.page.evaluate(_EXECUTE_JS, code))

    # ----- checking ---------------------------------------------------------------------------------

    def sources(self) -> list[str]:
        """Every cell's source text, in order."""
        return list(
            self.page.evaluate(
                """() => {
                const cells = window.jupyterapp.shell.currentWidget.content.model.cells;
                const out = [];
                for (let i = 0; i < cells.length; i++) out.push(cells.get(i).sharedModel.getSource());
                return out;
            }"""
            )
        )

    def outputs(self) -> list[list[dict[str, Any]]]:
        return list(self.page.evaluate(_OUTPUTS_JS))

    def problems(self) -> list[str]:
        """Error outputs, widgets that failed to display, and JavaScript errors; empty when all is well."""
        found = list(self.console_errors)
        for i, outs in enumerate(self.outputs()):
            for o in outs:
                if o.get("output_type") == "error":
                    found.append(f"cell {i}: {o['ename']}: {o['evalue']}")
        text = self.page.inner_text(".jp-Notebook")
        for bad in ("Error displaying widget", "interactive(children="):
            if bad in text:
                found.append(f"the page shows {bad!r}")
        return found

    def assert_clean(self) -> None:
        problems = self.problems()
        assert not problems, f"{self.path}:\n" + "\n".join(problems)

    def slider(self, label: str) -> Any:
        """The noUiSlider handle of the widget slider whose label is ``label``."""
        box = self.page.locator(".widget-slider").filter(has=self.page.locator(".widget-label", has_text=label))
        return box.first.locator(".noUi-handle").first

    def redraws(self) -> int:
        """Plots redrawn since the page was opened (a new inline image, or an image painted on a canvas)."""
        return int(self.page.evaluate("() => window.__redraws"))

    def key_to_redraw(self) -> float:
        """Seconds from the last key press to the last redraw (negative if none followed it)."""
        return float(self.page.evaluate("() => (window.__redrawAt - window.__keyAt) / 1000"))

    def close(self) -> None:
        self.page.close()


@pytest.fixture
def open_notebook(lab: JupyterLab, browser: Any, request: pytest.FixtureRequest) -> Iterator[Any]:
    """Open notebooks by path (relative to the scratch folder), in the browser on the kernel's machine or,
    with ``remote=True``, in the one on "another machine"; their kernels are shut down afterwards."""
    opened: list[Notebook] = []

    def _open(path: str, remote: bool = False) -> Notebook:
        context, url = request.getfixturevalue("remote_browser") if remote else (browser, lab.url)
        nb = Notebook(context, lab, path, f"ws{secrets.token_hex(4)}", url)
        opened.append(nb)
        return nb

    yield _open
    for nb in opened:
        nb.close()
    lab.stop_kernels()
