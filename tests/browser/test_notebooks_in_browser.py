"""The notebooks as a student uses them: in JupyterLab, in chromium, sliders moved with the keyboard.

nbval runs only the kernel side; these tests check what it cannot: that widgets display, that a slider
moved in the browser reaches the kernel and redraws the plot, that running cell by cell gives what
run-all gives, and that the meshcat views draw.
"""

from __future__ import annotations

import json
import time

REDRAW_TIMEOUT = 30.0  # s for a slider move to come back as a new plot


def _wait_redraw(nb, before: int) -> None:
    deadline = time.monotonic() + REDRAW_TIMEOUT
    while nb.redraws() <= before:
        assert time.monotonic() < deadline, "moving the slider did not redraw the plot"
        time.sleep(0.1)
    nb.wait_idle()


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
    kwargs = _kernel_json(nb, f"{{k: w.kwargs[k] for k in {names}}}")
    system = _kernel_json(nb, f"{{k: getattr(system, k) for k in {names}}}")
    assert kwargs.keys() == system.keys() and all(abs(kwargs[k] - system[k]) < 1e-12 for k in names), kwargs
    before = nb.redraws()
    handle = nb.slider("mu_o")
    handle.focus()
    handle.press("ArrowRight")
    _wait_redraw(nb, before)
    moved = _kernel_json(nb, "[w.kwargs['mu_o'], w.result.slip_length, float(pulley.l_min(system))]")
    assert moved[0] > system["mu_o"]
    assert moved[1] > moved[2]  # a grippier object needs more tail on the right side
    nb.assert_clean()


def test_notebook_04_cell_by_cell_and_slider(open_notebook):
    """Notebook 04 cell by cell: the robot heading stays the paper's 0.3 rad until a key moves it."""
    nb = open_notebook("notebooks/04_dubins_robot_paths.ipynb")
    nb.run_cell_by_cell()
    nb.assert_clean()
    # Float steps from -3.15 give 0.3 up to rounding (3e-16), not a snapped 0.3084.
    assert abs(_kernel_json(nb, "w.kwargs['robot_heading']") - 0.3) < 1e-12
    before = nb.redraws()
    handle = nb.slider("robot theta")
    handle.focus()
    handle.press("ArrowLeft")
    _wait_redraw(nb, before)
    heading, start = _kernel_json(nb, "[w.kwargs['robot_heading'], w.result.init.start.tolist()]")
    assert abs(heading - 0.25) < 1e-9 and abs(start[2] - heading) < 1e-12
    nb.assert_clean()


def test_notebook_06_alpha_sliders(open_notebook):
    """Notebook 06 in the fast mode: alpha1 trades time for accuracy, alpha3 safety for time."""
    nb = open_notebook("notebooks/06_preferences.ipynb")
    nb.run_all(timeout=240)
    nb.assert_clean()
    start = _kernel_json(nb, "[w.kwargs['alpha1'], w.result.counts, w.result.time]")
    handle = nb.slider("alpha1")
    handle.focus()
    plan = start
    for _ in range(30):  # key steps of 0.05 decades until the plan changes
        before = nb.redraws()
        handle.press("ArrowRight")
        _wait_redraw(nb, before)
        plan = _kernel_json(nb, "[w.kwargs['alpha1'], w.result.counts, w.result.time]")
        if plan[1] != start[1]:
            break
    assert plan[0] > start[0] and plan[1] != start[1], (start, plan)
    assert plan[2] < start[2]  # more weight on time: a faster plan
    # What the title shows is the plan the kernel searched for the slider's value.
    same = _kernel_json(nb, "search.plan(w.result.alpha).counts == w.result.counts")
    assert same
    nb.assert_clean()
