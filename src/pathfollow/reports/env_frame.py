"""One RGB frame of the car on its path: ``PathFollowEnv.render()`` (``render_mode="rgb_array"``).

The animation's view (``pathfollow animate``): the car to scale with its steered front wheels
(:func:`pathfollow.reports.run_plot.car_outline`), the reference path, the cones, the trail so
far, a camera that follows the car. Drawn on a figure of its own (no pyplot: no global state
shared with other figures of the process), made once per environment and redrawn per frame.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from pathfollow.reports.run_plot import car_outline

VIEW_HALF_WIDTH_M = 30.0  # as the animation: 60 m of road across
SIZE_PX = (480, 320)  # width, height


class EnvFrame:
    """Draws frames of one path (``path.x``, ``path.y``) and its cones for a car ``vehicle``."""

    def __init__(self, path: Any, vehicle: Any, cones: Any = None, size_px: tuple[int, int] = SIZE_PX) -> None:
        dpi = 80
        self.fig = Figure(figsize=(size_px[0] / dpi, size_px[1] / dpi), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.fig)
        ax = self.ax = self.fig.add_axes((0.08, 0.1, 0.9, 0.82))
        ax.plot(path.x, path.y, "k--", lw=0.8)
        if cones is not None and len(cones[0]):
            ax.plot(cones[0], cones[1], "^", color="orange", ms=4)
        self.trail, = ax.plot([], [], color="C0", lw=0.8, alpha=0.5)
        self.body, = ax.plot([], [], "C0-", lw=1.5)
        self.wheels = [ax.plot([], [], "k-", lw=1.5)[0] for _ in range(2)]
        self.title = ax.set_title("", fontsize=9)
        ax.set_aspect("equal", adjustable="box")
        ax.tick_params(labelsize=7)
        self.vehicle = vehicle

    def draw(self, x: float, y: float, yaw: float, steer: float, trail: Sequence[tuple[float, float]], text: str = "") -> np.ndarray:
        """The frame as an (height, width, 3) uint8 array."""
        body, wheels = car_outline(x, y, yaw, steer, self.vehicle)
        self.body.set_data(body[:, 0], body[:, 1])
        for line, w in zip(self.wheels, wheels):
            line.set_data(w[:, 0], w[:, 1])
        if trail:
            xs, ys = zip(*trail)
            self.trail.set_data(xs, ys)
        half_h = VIEW_HALF_WIDTH_M * self.fig.get_figheight() / self.fig.get_figwidth()
        self.ax.set_xlim(x - VIEW_HALF_WIDTH_M, x + VIEW_HALF_WIDTH_M)
        self.ax.set_ylim(y - half_h, y + half_h)
        self.title.set_text(text)
        self.canvas.draw()
        return np.array(self.canvas.buffer_rgba())[:, :, :3]  # a copy: the buffer is redrawn in place

    def close(self) -> None:
        self.fig.clear()
