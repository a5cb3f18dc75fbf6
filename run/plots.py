"""Result plots of a run (matplotlib, written as PNG files), drawn from plain arrays
(:mod:`run.plot_data` takes them out of a run's records) so that another process can
draw them. Each is a figure on Agg's canvas of its own, not pyplot's: pyplot would keep
every figure it made until closed, and costs a tenth of a second to import."""

from __future__ import annotations

import math
import threading
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from stack.config.schema import ArenaConfig
from stack.occupancy import OccupancyMap
from stack.perception.annotate import guard_band_edges

ROBOT_LAYOUT = {"left": 0.09, "right": 0.98, "top": 0.95, "bottom": 0.07, "hspace": 0.12}
"""Fixed margins of a robot's plot: ``tight_layout`` would draw each figure once more to
measure its labels, half the time a plot takes."""
TABLE_LAYOUT = {"left": 0.07, "right": 0.98, "top": 0.95}
"""Fixed margins of the table's plot, as :data:`ROBOT_LAYOUT`'s; the table keeps its aspect
inside them. Its bottom margin holds the axis's labels and, up to eight robots, the legend's
rows below them."""
TABLE_LAYOUT_BOTTOM = 0.08
LEGEND_ROW = 0.027
LEGEND_FRAME = 0.03
"""The height of one row of the table's legend and of its frame, shares of the figure's."""
LEGEND_COLUMNS = 4
COLOURS = colormaps["tab10"].colors  # type: ignore[attr-defined]
"""The robots' colours, in the order of their ids."""
PNG = {"compress_level": 3}
"""PNG compression: a third of the default's time for files a few per cent larger."""


def plot_table(
    path: Path,
    config: ArenaConfig,
    obstacles: list[np.ndarray],
    occupancy: OccupancyMap | None,
    routes: Mapping[int, np.ndarray],
    driven: Mapping[int, np.ndarray],
) -> None:
    """:func:`table_figure`, written to ``path``."""
    table_figure(config, obstacles, occupancy, routes, driven).savefig(path, dpi=110, pil_kwargs=PNG)


def table_figure(
    config: ArenaConfig,
    obstacles: list[np.ndarray],
    occupancy: OccupancyMap | None,
    routes: Mapping[int, np.ndarray],
    driven: Mapping[int, np.ndarray],
) -> Figure:
    """The table seen from above: obstacles, guard band, planned and driven (N, 2) paths."""
    swarm = len(driven) > 8  # no legend past eight robots: each start carries its id instead
    legend_rows = 0 if swarm or not driven else math.ceil(2 * len(driven) / LEGEND_COLUMNS)
    fig, ax = table_axes(config, obstacles, legend_rows)
    if occupancy is not None:
        for edge in guard_band_edges(occupancy):
            ax.plot(*np.vstack([edge, edge[:1]]).T, color="orange", lw=0.6)
    star = 6 if swarm else 12
    for k, (rid, xy) in enumerate(sorted(driven.items())):
        color = COLOURS[k % len(COLOURS)]
        if rid in routes:
            ax.plot(*routes[rid].T, "--", color=color, lw=1.2, label=f"robot {rid} planned")
        ax.plot(xy[:, 0], xy[:, 1], color=color, lw=1.8, label=f"robot {rid} driven")
        ax.plot(xy[0, 0], xy[0, 1], "o", color=color, ms=3 if swarm else 6)
        if swarm:
            ax.annotate(str(rid), xy[0], fontsize=5, color=color, xytext=(2, 2), textcoords="offset points")
        if rid in routes:
            ax.plot(*routes[rid][-1], "*", color=color, ms=star)
    if legend_rows:
        fig.legend(fontsize=7, loc="lower center", ncol=LEGEND_COLUMNS, bbox_to_anchor=(0.5, 0.005))
    ax.set_title("planned (dashed) and driven paths; guard band in orange")
    return fig


def figure(size: tuple[float, float]) -> Figure:
    """A figure of ``size`` inches on a canvas of its own."""
    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    return fig


def table_axes(config: ArenaConfig, obstacles: list[np.ndarray], legend_rows: int = 0) -> tuple[Figure, Axes]:
    """A figure of the table seen from above, in metres, its edge and ``obstacles`` ((N, 2)
    outlines) drawn, in :data:`TABLE_LAYOUT`'s margins with room below for ``legend_rows``
    rows of a figure's legend: the axes a table's plot draws its tracks on."""
    fig = figure((9, 6.4))
    legend = LEGEND_FRAME + LEGEND_ROW * legend_rows if legend_rows else 0.0
    fig.subplots_adjust(**TABLE_LAYOUT, bottom=TABLE_LAYOUT_BOTTOM + legend)
    ax = fig.add_subplot()
    w, h = config.table.width_m, config.table.height_m
    ax.add_patch(Rectangle((0, 0), w, h, fill=False, lw=1.5, color="k"))
    for outline in obstacles:
        ax.fill(*np.vstack([outline, outline[:1]]).T, color="0.25")
    ax.set_xlim(-0.02, w + 0.02)
    ax.set_ylim(-0.02, h + 0.02)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    return fig, ax


def plot_robot(path: Path, robot_id: int, series: Mapping[str, np.ndarray]) -> None:
    """:func:`robot_figure`, written to ``path``: drawn on this thread's kept figure."""
    kept = getattr(_KEPT, "robot", None)
    if kept is None:
        kept = _KEPT.robot = RobotFigure()
    kept.show(robot_id, series).savefig(path, dpi=100, pil_kwargs=PNG)


def robot_figure(robot_id: int, series: Mapping[str, np.ndarray]) -> Figure:
    """Heading against its setpoint, position error and wheel speeds over time; ``series``
    holds the columns :data:`run.plot_data.ROBOT_SERIES` names. A controller with no heading
    setpoint of its own (a lab program's: its heading errors are NaN) gets none drawn, rather
    than one equal to the heading."""
    return RobotFigure().show(robot_id, series)


class RobotFigure:
    """A robot's plot, kept to draw the next robot's on. Making a figure and the ticks of its
    three axes took half of a plot's time, and a run draws one for each robot, a console one
    for each robot each time it writes its results."""

    def __init__(self) -> None:
        fig = figure((9, 8))
        axes = fig.subplots(3, 1, sharex=True, gridspec_kw=ROBOT_LAYOUT)
        self.figure, self.axes = fig, axes
        (self.heading,) = axes[0].plot([], [], label="heading (unwrapped)")
        (self.setpoint,) = axes[0].plot([], [], "--", label="setpoint (bearing of the target)")
        axes[0].set_ylabel("deg")
        (self.error,) = axes[1].plot([], [], color="tab:red")
        axes[1].set_ylabel("position error [mm]")
        (self.left,) = axes[2].plot([], [], label="left")
        (self.right,) = axes[2].plot([], [], label="right")
        axes[2].set_ylabel("wheel [RPM]")
        axes[2].set_xlabel("time [s]")
        axes[2].legend(fontsize=8)

    def show(self, robot_id: int, series: Mapping[str, np.ndarray]) -> Figure:
        """The figure, showing ``series`` (:func:`robot_figure`)."""
        t = series["t_s"]
        heading = series["heading_unwrapped_rad"]
        error = series["heading_error_rad"]
        self.heading.set_data(t, np.degrees(heading))
        if self.setpoint.axes is not None:  # drawn last time
            self.setpoint.remove()
        if not np.isnan(error).any():
            self.setpoint.set_data(t, np.degrees(heading + error))
            self.axes[0].add_line(self.setpoint)
        self.axes[0].legend(fontsize=8)
        self.error.set_data(t, series["position_error_m"] * 1e3)
        self.left.set_data(t, series["left_rpm"])
        self.right.set_data(t, series["right_rpm"])
        for ax in self.axes:
            ax.relim()
            ax.autoscale_view()
        self.axes[0].set_title(f"robot {robot_id}")
        return self.figure


_KEPT = threading.local()
"""Each thread's kept :class:`RobotFigure` (a console draws on its results thread while a run
draws on its own)."""
