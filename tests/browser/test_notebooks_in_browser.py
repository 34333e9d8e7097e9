"""The notebooks as a student uses them: in JupyterLab, in chromium, sliders moved with the keyboard.

nbval runs only the kernel side; these tests check what it cannot: that widgets display, that a slider
moved in the browser reaches the kernel and redraws the plot, that running cell by cell gives what
run-all gives, and that the meshcat views draw.
"""

from __future__ import annotations

import io
import json
import os
import time
from typing import Any

import numpy as np
import pytest
from PIL import Image  # matplotlib's dependency

from tailkit.system import TailSystem
from tailkit.viz.meshcat_view import Frame, MeshcatView
from tailkit.world import World

REDRAW_TIMEOUT = 30.0  # s for a slider move to come back as a new plot
# Key press to redrawn plot of a tailkit.viz.live figure, median over the steps. The goal is 100 ms on an
# idle machine; on a shared, loaded one the measured value is printed and the bound is LIVE_LIMIT_LOADED.
LIVE_LIMIT = 0.100
LIVE_LIMIT_LOADED = 0.5
LIVE_STEPS = 8


def _wait_redraw(nb, before: int) -> None:
    deadline = time.monotonic() + REDRAW_TIMEOUT
    while nb.redraws() <= before:
        assert time.monotonic() < deadline, "moving the slider did not redraw the plot"
        time.sleep(0.01)
    nb.wait_idle()


def _step_latencies(nb, label: str, key: str, steps: int = LIVE_STEPS) -> tuple[list[float], list[dict]]:
    """Press ``key`` on slider ``label`` ``steps`` times; each time, seconds from key press to redrawn plot,
    and the kernel's compute and draw times of that redraw."""
    handle = nb.slider(label)
    handle.focus()
    latencies, timings = [], []
    for _ in range(steps):
        before = nb.redraws()
        handle.press(key)
        _wait_redraw(nb, before)
        latencies.append(nb.key_to_redraw())
        timings.append(_kernel_json(nb, "live.timings"))
    return latencies, timings


def _check_live(nb, label: str, key: str) -> None:
    """The slider's redraws are live: key press to redrawn plot, with the kernel's compute and draw times."""
    _check_latencies(nb, label, *_step_latencies(nb, label, key))


def _check_latencies(nb, label: str, latencies: list[float], timings: list[dict]) -> None:
    """Print the key-press-to-redraw times of slider ``label`` with the kernel's compute and draw times of
    the same redraws; their median is live."""
    load = os.getloadavg()[0] / (os.cpu_count() or 1)
    median = float(np.median(latencies))
    compute, draw = (float(np.median([t[k] for t in timings])) for k in ("compute", "draw"))
    print(
        f"{nb.path} {label!r}: key press to redrawn plot median {1e3 * median:.0f} ms "
        f"({', '.join(f'{1e3 * t:.0f}' for t in latencies)} ms); in the kernel, median compute {1e3 * compute:.1f} ms, "
        f"draw {1e3 * draw:.0f} ms; load {load:.2f} a core"
    )
    assert len(timings) == len(latencies) and all(t > 0 for t in latencies), latencies
    assert median <= (LIVE_LIMIT if load < 0.5 else LIVE_LIMIT_LOADED), (median, load)


def _kernel_json(nb, expression: str):
    out = nb.execute(f"import json as _j; print(_j.dumps({expression}))")
    assert not out.startswith("ERROR"), out
    return json.loads(out)


def test_notebook_01_cell_by_cell_and_slider(open_notebook):
    """Run cell by cell, every assert holds (the defaults are on their sliders' grids); a key moves mu_o."""
    nb = open_notebook("notebooks/01_free_body_pulley.ipynb")
    nb.run_cell_by_cell()
    nb.assert_clean()
    # The widget's values are the paper's, not values the browser snapped to its grid.
    names = ("M_o", "mu_o", "M_t", "mu_t", "L", "mu_ot")
    kwargs = _kernel_json(nb, f"{{k: live.kwargs[k] for k in {names}}}")
    system = _kernel_json(nb, f"{{k: getattr(system, k) for k in {names}}}")
    assert kwargs.keys() == system.keys() and all(abs(kwargs[k] - system[k]) < 1e-12 for k in names), kwargs
    before = nb.redraws()
    handle = nb.slider("mu_o")
    handle.focus()
    handle.press("ArrowRight")
    _wait_redraw(nb, before)
    moved = _kernel_json(nb, "[live.kwargs['mu_o'], live.result[1].slip_length, float(pulley.l_min(system))]")
    assert moved[0] > system["mu_o"]
    assert moved[1] > moved[2]  # a grippier object needs more tail on the right side
    # The U0 limit follows the computed L_min: L - slip_length of the drawn profile.
    limit = _kernel_json(nb, "[float(artists.limit[0].get_xdata()[0]), live.result[0].L - live.result[1].slip_length]")
    assert abs(limit[0] - limit[1]) < 1e-12, limit
    _check_live(nb, "L (m)", "ArrowRight")
    nb.assert_clean()


def test_notebook_04_cell_by_cell_and_slider(open_notebook):
    """Notebook 04 cell by cell: the robot heading stays the paper's 0.3 rad until a key moves it."""
    nb = open_notebook("notebooks/04_dubins_robot_paths.ipynb")
    nb.run_cell_by_cell()
    nb.assert_clean()
    # Float steps from -3.15 give 0.3 up to rounding (3e-16), not a snapped 0.3084.
    assert abs(_kernel_json(nb, "live.kwargs['robot_heading']") - 0.3) < 1e-12
    before = nb.redraws()
    handle = nb.slider("robot theta")
    handle.focus()
    handle.press("ArrowLeft")
    _wait_redraw(nb, before)
    heading, start = _kernel_json(nb, "[live.kwargs['robot_heading'], live.result.init.start.tolist()]")
    assert abs(heading - 0.25) < 1e-9 and abs(start[2] - heading) < 1e-12
    _check_live(nb, "phi (rad)", "ArrowRight")
    nb.assert_clean()


def test_notebook_06_alpha_sliders(open_notebook):
    """Notebook 06: moving alpha1 from 1e-5 up the slider, the plot's title passes through the paper's four
    kinds of plan in Fig. 8's order (U0-only, U1-only, the mix, U2-only) and each step redraws live; alpha3
    trades safety for time on the obstacle tree, as live."""
    nb = open_notebook("notebooks/06_preferences.ipynb")
    nb.run_all()
    nb.assert_clean()
    state = (
        "[live.kwargs['alpha1'], live.axes[0].get_title(), search.plan(live.result.alpha).counts == live.result.counts]"
    )
    alpha1, title, same = _kernel_json(nb, state)
    assert alpha1 == pytest.approx(1e-5) and same
    kinds, latencies, timings = [title.split(": ")[1]], [], []
    handle = nb.slider("alpha1")
    handle.focus()
    while alpha1 < 1e-2 * 0.99:  # key steps of 0.05 decades to the slider's end
        before = nb.redraws()
        handle.press("ArrowRight")
        _wait_redraw(nb, before)
        latencies.append(nb.key_to_redraw())
        timings.append(_kernel_json(nb, "live.timings"))
        alpha1, title, same = _kernel_json(nb, state)
        assert same, title  # the title shows the plan the kernel searched for the slider's value
        if title.split(": ")[1] != kinds[-1]:
            kinds.append(title.split(": ")[1])
    paper_kinds = [k for k in kinds if k in ("U0-only", "U1-only", "mix", "U2-only")]
    print(f"notebook 06 alpha1 from 1e-5 to 1e-2: {' -> '.join(kinds)}")
    assert list(dict.fromkeys(paper_kinds)) == ["U0-only", "U1-only", "mix", "U2-only"], kinds
    _check_latencies(nb, "alpha1", latencies, timings)
    # alpha3 searches the obstacle tree, its weight taken from time and accuracy alike (the default), so
    # the chosen plan's J3 cannot grow, and each redraw is the plan searched for the slider's values.
    state = (
        "[w12.kwargs['alpha3'], w12.result.costs['J3'], search12.plan(w12.result.alpha).counts == w12.result.counts]"
    )
    previous = _kernel_json(nb, state)
    assert previous[0] == 0.0 and previous[2]
    handle = nb.slider("alpha3")
    handle.focus()
    latencies, timings = [], []
    for _ in range(LIVE_STEPS):
        before = nb.redraws()
        handle.press("ArrowRight")
        _wait_redraw(nb, before)
        latencies.append(nb.key_to_redraw())
        timings.append(_kernel_json(nb, "w12.timings"))
        now = _kernel_json(nb, state)
        assert now[0] == pytest.approx(previous[0] + 0.05) and now[2], (previous, now)
        assert now[1] <= previous[1] + 1e-9, (previous, now)
        previous = now
    _check_latencies(nb, "alpha3", latencies, timings)
    nb.assert_clean()


# --------------------------------------------------------------------------------------------------
# meshcat
# --------------------------------------------------------------------------------------------------

WEBGL_SETTLE = 3.0  # s for meshcat to load its scene and draw


def _colours(png: bytes) -> tuple[int, int]:
    """Distinct colours in a screenshot, and the width (px) of the robot's blue box in it."""
    image = _rgb(png)
    distinct = len(np.unique(image.reshape(-1, 3), axis=0))
    cols = np.flatnonzero(_robot_pixels(image).any(axis=0))
    return distinct, int(cols.max() - cols.min() + 1) if cols.size else 0


def _rgb(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(float)


def _robot_pixels(image: np.ndarray) -> np.ndarray:
    # The robot body's hue (0x1F77B4: r/b 0.17, g/b 0.66) at any shade; meshcat's sky has more red or less green.
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return (b > 100) & (r < 0.3 * b) & (g > 0.5 * b) & (g < 0.8 * b)


def _object_pixels(image: np.ndarray) -> np.ndarray:
    # The object's red (0xD62728: g/r 0.18, b/r 0.19) at any shade; the obstacles' brown has g/r 0.64.
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return (r > 90) & (g < 0.3 * r) & (b < 0.3 * r)


def _framing(png: bytes) -> dict[str, Any]:
    """Where the robot and the object are in a screenshot: their widths (px), the sides (px) of squares of
    their areas, their centres as fractions of the frame (0 top/left, 1 bottom/right), and the number of
    distinct colours."""
    image = _rgb(png)
    h, w = image.shape[:2]
    out: dict[str, Any] = {"colours": len(np.unique(image.reshape(-1, 3), axis=0)), "frame": (w, h)}
    for name, mask in (("robot", _robot_pixels(image)), ("object", _object_pixels(image))):
        rows, cols = np.nonzero(mask)
        if rows.size == 0:
            out[name] = None
            continue
        out[name] = {
            "px": int(cols.max() - cols.min() + 1),
            "side": round(float(np.sqrt(rows.size)), 1),
            "x": round(float(cols.mean()) / w, 3),
            "y": round(float(rows.mean()) / h, 3),
        }
    return out


def _assert_framed(what: str, png: bytes) -> None:
    """Non-blank, with the robot and the object large enough to see and in the middle third (across and down)."""
    f = _framing(png)
    print(f"{what}: {f}")
    assert f["colours"] > 200, f"{what} looks blank: {f}"
    for name, least in MIN_SIDE.items():
        part = f[name]
        assert part is not None and part["side"] >= least, f"{what}: the {name} is not visible enough: {f}"
        assert all(1 / 3 <= part[k] <= 2 / 3 for k in "xy"), f"{what}: the {name} is not in the middle third: {f}"


# The robot (0.25 x 0.15 m) and the object (0.1 m across) at least this big in an output cell's 948 x 501 px
# frame, as the side (px) of a square of their pixels' area, which does not depend on their heading. Measured
# after notebook 07's run: 36 and 25 px in the fast mode, 39 and 31 px in the full mode.
MIN_SIDE = {"robot": 30.0, "object": 20.0}
VIEW_OUTPUT_BYTES = 5_000  # the live view's and the replay's outputs in the saved notebook: links, not pages


def _frame_png(nb, index: int) -> bytes:
    frames = nb.page.locator(".jp-OutputArea-output iframe")
    frames.nth(index).scroll_into_view_if_needed()
    time.sleep(WEBGL_SETTLE)
    return frames.nth(index).screenshot()


def test_notebook_07_views_from_another_machine(open_notebook):
    """Notebook 07 up to its replay in a browser on "another machine" (its own network namespace, JupyterLab
    reached only through a forwarded port, as over an SSH tunnel or on a JupyterHub): the live view comes
    through JupyterLab's own server and draws the run, framed; so does the replay, linked beside the notebook."""
    nb = open_notebook("notebooks/07_live_execution.ipynb", remote=True)
    assert nb.url != nb.lab.url  # the browser knows JupyterLab by the forwarded port only
    replay_cell = next(i for i, src in enumerate(nb.sources()) if "export_html" in src)
    nb.run_cells(replay_cell)
    nb.assert_clean()
    direct, proxied = _kernel_json(nb, "[view.url, view.notebook_url]")
    srcs = nb.page.eval_on_selector_all(".jp-OutputArea-output iframe", "els => els.map(e => e.src)")
    assert srcs[0] == nb.url + proxied, (srcs, proxied)  # the live view, on JupyterLab's address
    assert srcs[1].startswith(f"{nb.url}/files/notebooks/replays/07_live_execution.html"), srcs  # the replay file
    # The kernel's own 127.0.0.1 is out of this browser's reach: the live view is drawn through JupyterLab.
    probe = nb.page.context.new_page()
    try:
        with pytest.raises(Exception, match="ERR_CONNECTION_REFUSED"):
            probe.goto(direct, timeout=30_000)
    finally:
        probe.close()
    _assert_framed("live view", _frame_png(nb, 0))
    _assert_framed("replay", _frame_png(nb, 1))
    nb.command("docmanager:save")  # (awaited: the file is written when this returns)
    saved = json.loads((nb.lab.folder / "notebooks/07_live_execution.ipynb").read_text())
    sizes = [len(json.dumps(c.get("outputs", []))) for c in saved["cells"]]
    views = [i for i, c in enumerate(saved["cells"]) if "IFrame(" in "".join(c["source"])]
    print(f"saved notebook 07: outputs of cells {views} {[sizes[i] for i in views]} bytes, all cells {sum(sizes)}")
    assert len(views) == 2 and all(sizes[i] < VIEW_OUTPUT_BYTES for i in views), sizes
    nb.assert_clean()


def test_exported_replay_draws(browser, scratch):
    """A replay exported to a file draws the scene when opened on its own."""
    n = 8
    frames = []
    for k, s in enumerate(np.linspace(0.0, 1.0, 10)):
        robot = np.array([-1.6 + 2.0 * s, 1.0 - 1.5 * s, -0.6])
        links = robot + np.outer(np.arange(1, n + 1), [-0.09 * np.cos(-0.6), -0.09 * np.sin(-0.6), 0.0])
        frames.append(Frame(0.5 * k, robot, links, [-1.0 + 1.8 * s, 1.0 - 1.8 * s, 2.0 * s]))
    with MeshcatView(World.paper(), TailSystem.paper(), n) as view:
        view.animate(frames, fps=10, play=False)
        path = view.export_html(scratch / "replay.html")
    page = browser.new_page()
    errors = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    try:
        page.goto(path.as_uri())
        time.sleep(WEBGL_SETTLE)
        distinct, robot_px = _colours(page.screenshot())
    finally:
        page.close()
    assert not errors, errors
    assert distinct > 200 and robot_px >= 30, (distinct, robot_px)
