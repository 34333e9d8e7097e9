"""Tests of the live slider plot: in-place redraws, blitting, rescaling, coalescing and bad input."""

from __future__ import annotations

import asyncio
import io

import numpy as np
import pytest
from ipywidgets import FloatSlider
from PIL import Image

from tailkit import pulley
from tailkit.errors import ParameterError
from tailkit.system import TailSystem
from tailkit.viz import plots
from tailkit.viz.live import LivePlot

SYSTEM = TailSystem.paper()


def _profile(L: float, mu_o: float) -> tuple[TailSystem, pulley.DragProfile]:
    s = SYSTEM.replace(L=L, mu_o=mu_o)
    return s, pulley.drag_profile(s, np.linspace(0.0, 1.2 * L, 241))


def _live(interval: float = 0.0) -> tuple[LivePlot, plots.DragProfileArtists]:
    widgets = {
        "L": FloatSlider(value=0.7, min=0.4, max=1.5, step=0.05),
        "mu_o": FloatSlider(value=0.65, min=0.1, max=1.0, step=0.05),
    }
    holder: list[plots.DragProfileArtists] = []
    live = LivePlot(
        _profile, lambda r: holder[0].update(r[1], r[0]), widgets, figsize=(8, 3), ncols=2, interval=interval
    )
    holder.append(plots.DragProfileArtists(live.axes, animated=True))
    live.redraw()
    return live, holder[0]


def test_every_change_redraws_the_same_figure_in_place():
    live, artists = _live()
    figure, line = live.figure, artists.lines["object_travel"]
    live.widgets["mu_o"].value = 0.7
    live.widgets["L"].value = 0.8
    assert live.draws == 3 and live.figure is figure and artists.lines["object_travel"] is line
    s, p = live.result
    assert live.kwargs == {"L": 0.8, "mu_o": 0.7} and s.L == 0.8 and s.mu_o == 0.7
    assert np.array_equal(line.get_xdata(), p.robot_travel)
    # The U0 limit is L - L_min with the computed L_min, not the paper's measured 0.20 m.
    assert artists.limit[0].get_xdata()[0] == pytest.approx(0.8 - p.slip_length)
    assert set(live.timings) == {"compute", "draw"} and all(t > 0 for t in live.timings.values())
    assert "compute" in live.status.value and "draw" in live.status.value


def test_the_view_follows_the_data_but_not_every_step():
    live, _ = _live()
    x0 = live.axes[0].get_xlim()
    live.widgets["L"].value = 0.75  # fits in the headroom of the first view
    assert live.axes[0].get_xlim() == x0
    live.widgets["L"].value = 1.5  # leaves it
    s, p = live.result
    lo, hi = live.axes[0].get_xlim()
    assert lo <= 0.0 and hi >= p.robot_travel[-1] and live.axes[0].get_xlim() != x0


def test_the_blitted_frame_equals_a_full_redraw():
    """What the canvas sends after a blitted step is what a fresh full draw of the figure gives."""
    live, _ = _live()
    # Two steps within the view (blitted), back to the first values: the legends' "best" places, chosen
    # on the first draw, are those of a full draw of these values.
    live.widgets["mu_o"].value = 0.7
    live.widgets["mu_o"].value = 0.65
    assert live.draws == 3
    blitted = np.asarray(live.canvas.get_renderer().buffer_rgba()).copy()
    for artist in live.figure.findobj(lambda a: a.get_animated()):
        artist.set_animated(False)
    live.canvas.draw()
    full = np.asarray(live.canvas.get_renderer().buffer_rgba())
    # Only where the blitted lines cross a legend (drawn over it, not under) do pixels differ visibly.
    differ = np.abs(blitted.astype(int) - full).max(axis=-1) > 20
    assert differ.mean() < 0.005, differ.mean()


def test_the_frames_sent_rebuild_the_figure_in_the_browser():
    """The PNG frames the canvas sends, a whole one and then diffs laid over it as ipympl's front end does
    (transparent pixels keep the old ones), give the rendered figure at every step."""
    live, _ = _live()
    frames: list[tuple[str, np.ndarray]] = []

    def send(content=None, buffers=None):
        if buffers:
            png = np.asarray(Image.open(io.BytesIO(bytes(buffers[0]))).convert("RGBA"))
            frames.append((live.canvas._image_mode, png))

    live.canvas.send = send
    live.canvas.syncing_data_url = False  # as after the browser's "initialized" message
    live.canvas.handle_event({"type": "refresh"})  # the browser asks for a whole frame
    shown = None
    for L, mu_o in ((0.75, 0.65), (0.75, 0.7), (1.5, 0.7), (1.45, 0.3)):  # blitted and rescaled steps
        live.widgets["L"].value, live.widgets["mu_o"].value = L, mu_o
        for mode, png in frames:
            assert shown is not None or mode == "full"
            shown = png.copy() if mode == "full" else np.where(png[..., 3:] == 0, shown, png)
        frames.clear()
        assert np.array_equal(shown, np.asarray(live.canvas.get_renderer().buffer_rgba())), (L, mu_o)
    assert live.draws == 6


def test_steps_closer_than_the_interval_are_drawn_once_with_the_newest_values():
    async def drag():
        live, _ = _live(interval=0.2)
        for v in (0.75, 0.8, 0.85, 0.9):
            live.widgets["L"].value = v
        assert live.draws == 1  # the first redraw is recent: all four wait for the interval
        await asyncio.sleep(0.4)
        return live

    live = asyncio.run(drag())
    assert live.draws == 2 and live.kwargs["L"] == 0.9 and live.result[0].L == 0.9


def test_bad_arguments_say_what_is_allowed():
    with pytest.raises(ParameterError, match="at least one widget"):
        LivePlot(_profile, lambda r: None, {})
    with pytest.raises(ParameterError, match="interval"):
        LivePlot(_profile, lambda r: None, {"L": FloatSlider()}, interval=-1.0)
