"""Sliders that redraw a persistent figure in place, for the notebooks' "try it" cells.

`ipywidgets.interactive` with the inline backend rebuilds the whole figure and encodes a new PNG on
every slider step: 0.3 s idle and over a second on a loaded machine, where the work behind the plot
(a plan search, a drag profile) takes under a millisecond. `LivePlot` keeps one figure on an ipympl
canvas instead. On each change it calls ``compute(**values)`` (the model: a search, a profile) and then
``update(result)``, which changes the existing artists (``set_data``, ``set_text``). Artists marked
``animated`` are drawn over a cached background of everything else (matplotlib's blitting), so a step
re-renders only them; the axes rescale, with a full redraw, only when the data leave the view or fill
less than half of it. The canvas then sends only the pixels that changed, as a PNG encoded for speed
(`PNG_LEVEL`). Changes that come faster than ``interval`` (a drag) are coalesced: the first is drawn at
once, the rest wait for the interval and only the newest is drawn. A line under the plot gives the
compute time and the draw time (rendering, encoding and sending the frame) separately.

A figure at most about 940 px wide (``figsize`` 9.4 in at 100 dpi) fits JupyterLab's output area (948 px),
and the pixels a step encodes scale with its area: keep live figures that size.

Usage (the widgets are any ipywidgets value widgets; their keys are ``compute``'s keyword arguments)::

    live = LivePlot(profile_for, draw_profile, {"L": FloatSlider(...)}, figsize=(9.4, 3.6), ncols=2)
    ...  # make the artists on live.axes once; draw_profile(result) updates them
    live.show()  # draws the defaults and displays sliders, figure and timings
    live.result, live.kwargs, live.timings  # the last result, the values it was computed for, times (s)
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable, Mapping
from io import BytesIO
from typing import Any

import numpy as np
from ipympl.backend_nbagg import Canvas, FigureManager
from ipywidgets import HTML, ValueWidget, VBox
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from tailkit.errors import ParameterError

#: Slider steps closer together than this (s) are coalesced into one redraw of the newest values.
INTERVAL = 0.05
#: zlib level of the frames sent to the browser. Encoding a step of notebook 01's 1100 x 400 px figure took
#: 35 ms at Pillow's default (6) and 16 ms at level 1, for a frame 1.3 times as large (39 kB against 29 kB):
#: even a 10 Mbit/s link to a remote JupyterLab carries the extra 10 kB in 8 ms.
PNG_LEVEL = 1


class _Canvas(Canvas):
    """ipympl's canvas, its frames encoded at `PNG_LEVEL`: at the default level the encoding was the largest
    part of a blitted step.

    The frame is matplotlib's (webagg's ``get_diff_image``): the whole figure, or, once the browser holds a
    frame, only the pixels that changed since it, the rest transparent.
    """

    # Set by matplotlib's webagg canvas, which this method's bookkeeping follows.
    _png_is_old: bool
    _force_full: bool
    _last_buff: np.ndarray

    def get_diff_image(self) -> bytes | None:
        if not self._png_is_old:
            return None
        pixels = np.asarray(self.get_renderer().buffer_rgba())
        buff = pixels.view(np.uint32).squeeze(2)  # one compare a pixel
        # A transparent pixel in the frame would leave the browser's old one showing: send it whole.
        full = self._force_full or buff.shape != self._last_buff.shape or bool((pixels[:, :, 3] != 255).any())
        self.set_image_mode("full" if full else "diff")
        output = buff if full else np.where(buff != self._last_buff, buff, 0)
        self._last_buff, self._force_full, self._png_is_old = buff.copy(), False, False
        with BytesIO() as png:
            Image.fromarray(output.view(np.uint8).reshape(*output.shape, 4)).save(
                png, format="png", compress_level=PNG_LEVEL
            )
            return png.getvalue()


class LivePlot:
    """Widgets, a figure drawn once, and the in-place redraw that links them.

    Args:
        compute: called with every widget's value by name; its return value is passed to ``update``.
        update: changes the artists on ``axes`` to show a result; must not clear or rebuild the figure.
        widgets: name -> value widget; the names are ``compute``'s keyword arguments.
        figsize: figure size (inches); nrows, ncols: the grid of axes (``axes`` is one Axes for 1 x 1).
        interval: slider steps closer together than this (s) are coalesced (see `INTERVAL`).
        title: the figure's suptitle (optional).
    Attributes:
        figure, axes, canvas: the matplotlib figure, its axes and its ipympl canvas (a widget).
        result, kwargs: the last result drawn and the values it was computed for.
        timings: {"compute": s, "draw": s} of the last redraw; draws: how many redraws so far.
    """

    def __init__(
        self,
        compute: Callable[..., Any],
        update: Callable[[Any], None],
        widgets: Mapping[str, ValueWidget],
        figsize: tuple[float, float] = (6.0, 4.0),
        nrows: int = 1,
        ncols: int = 1,
        interval: float = INTERVAL,
        title: str | None = None,
    ) -> None:
        if not widgets:
            raise ParameterError("LivePlot needs at least one widget (name -> ipywidgets value widget); got none")
        if not interval >= 0.0:
            raise ParameterError(f"interval must be a number of seconds >= 0; got {interval!r}")
        self.compute, self.update, self.widgets, self.interval = compute, update, dict(widgets), float(interval)
        # A Figure made without pyplot: the inline backend never shows it a second time.
        self.figure = Figure(figsize=figsize)
        if title:
            self.figure.suptitle(title)
        axes = self.figure.subplots(nrows, ncols, squeeze=False)
        self.axes = axes[0, 0] if axes.size == 1 else (axes.ravel() if 1 in (nrows, ncols) else axes)
        self.canvas = _Canvas(self.figure)
        self.canvas.manager = FigureManager(self.canvas, 0)
        self.canvas.header_visible = False
        self.canvas.toolbar_position = "right"
        self.status = HTML()
        self.result: Any = None
        self.kwargs: dict[str, Any] = {}
        self.timings = {"compute": float("nan"), "draw": float("nan")}
        self.draws = 0
        self._last = -np.inf  # monotonic time of the last redraw
        self._pending: asyncio.TimerHandle | None = None
        self._background: Any = None  # the rendered figure without its animated artists
        self._animated: list[Any] = []  # the animated artists in z-order, found on every full draw
        self._scaled: list[tuple[Any, str, Callable[..., Any]]] = []  # (axes, interval, setter) rescaled here
        for w in self.widgets.values():
            w.observe(self._changed, names="value")
        # Every full draw, ours or the canvas's own (the browser connecting, a resize, the toolbar's zoom),
        # caches the background and adds the animated artists, which a full draw leaves out.
        self.canvas.mpl_connect("draw_event", self._drawn)

    @property
    def values(self) -> dict[str, Any]:
        """The widgets' current values by name."""
        return {k: w.value for k, w in self.widgets.items()}

    def redraw(self) -> None:
        """Compute for the widgets' current values, update the artists and send the changed pixels."""
        self._pending = None
        kwargs = self.values
        t0 = time.perf_counter()
        result = self.compute(**kwargs)
        t1 = time.perf_counter()
        self.update(result)
        first = self._background is None
        if self._rescale(first) or first:
            if first:
                # Lay the figure out once, for the first result; later draws keep that layout.
                self.figure.tight_layout()
            FigureCanvasAgg.draw(self.canvas)  # renders; _drawn adds the animated artists
        else:
            self.canvas.restore_region(self._background)
            self._draw_animated()
        if not self.canvas.syncing_data_url:  # a browser shows the canvas: send it the changed pixels
            self.canvas.blit(self.figure.bbox)
        t2 = time.perf_counter()
        self.result, self.kwargs, self.draws, self._last = result, kwargs, self.draws + 1, time.monotonic()
        self.timings = {"compute": t1 - t0, "draw": t2 - t1}
        self.status.value = f"<small>compute {1e3 * (t1 - t0):.1f} ms, draw {1e3 * (t2 - t1):.0f} ms</small>"

    def _draw_animated(self) -> None:
        for artist in self._animated:
            self.figure.draw_artist(artist)

    def _drawn(self, _event: Any) -> None:
        self._background = self.canvas.copy_from_bbox(self.figure.bbox)
        # In z-order, as a full draw would stack them.
        self._animated = sorted(self.figure.findobj(lambda a: a.get_animated()), key=lambda a: a.get_zorder())
        self._draw_animated()

    def _rescale(self, first: bool = False) -> bool:
        """Rescale the axes whose data left their view or fills less than half of it; True if any did.

        On the ``first`` draw every axis that autoscales is taken over (matplotlib's own autoscaling is
        switched off for it) and rescaled. The new view leaves a quarter of the data's span free above it
        (and 5 % below), so that the next steps of a slider that grows the data still fit and are blitted.
        """
        if first:
            self._scaled = [
                (ax, interval, set_lim)
                for ax in self.figure.axes
                for on, interval, set_lim in (
                    (ax.get_autoscalex_on(), "intervalx", ax.set_xlim),
                    (ax.get_autoscaley_on(), "intervaly", ax.set_ylim),
                )
                if on
            ]
        changed = False
        for ax, interval, set_lim in self._scaled:
            ax.relim()
            d0, d1 = getattr(ax.dataLim, interval)
            v0, v1 = sorted(getattr(ax.viewLim, interval))
            span = d1 - d0
            fits = v0 <= d0 and d1 <= v1 and span >= 0.5 * (v1 - v0)
            if np.isfinite(span) and span > 0 and (first or not fits):
                set_lim(d0 - 0.05 * span, d1 + 0.25 * span, auto=False)
                changed = True
        return changed

    def _changed(self, _change: Any) -> None:
        wait = self._last + self.interval - time.monotonic()
        if wait <= 0.0:
            if self._pending is not None:
                self._pending.cancel()
            self.redraw()
            return
        if self._pending is not None:
            return  # a redraw is already due; it reads the newest values when it runs
        try:
            loop = asyncio.get_running_loop()
        except RuntimeError:  # no event loop (a plain script): draw now
            self.redraw()
            return
        self._pending = loop.call_later(wait, self.redraw)

    def widget(self) -> VBox:
        """The sliders, the figure and the timing line as one widget."""
        return VBox([*self.widgets.values(), self.canvas, self.status])

    def show(self) -> None:
        """Draw the widgets' defaults and display everything."""
        from IPython.display import display

        self.redraw()
        display(self.widget())
