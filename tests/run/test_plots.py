"""A robot's plot draws its heading's setpoint only for a controller that has one: a lab
program's heading errors are NaN, and its plot shows no setpoint equal to its heading."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pytest

from run.plots import robot_figure


def series(heading_error_rad: np.ndarray) -> dict[str, np.ndarray]:
    t = np.linspace(0.0, 1.0, 11)
    return {
        "t_s": t,
        "heading_unwrapped_rad": 0.5 * t,
        "heading_error_rad": heading_error_rad,
        "position_error_m": np.zeros_like(t),
        "left_rpm": np.zeros_like(t),
        "right_rpm": np.zeros_like(t),
    }


def test_the_setpoint_is_drawn_for_a_controller_that_has_one_and_left_out_for_a_program():
    followed = robot_figure(1, series(np.full(11, 0.1)))
    lines = followed.axes[0].get_lines()
    assert [line.get_label() for line in lines] == ["heading (unwrapped)", "setpoint (bearing of the target)"]
    assert np.degrees(0.5 * 1.0 + 0.1) == pytest.approx(lines[1].get_ydata()[-1])
    program = robot_figure(1, series(np.r_[np.zeros(2), np.full(9, np.nan)]))
    assert [line.get_label() for line in program.axes[0].get_lines()] == ["heading (unwrapped)"]
    plt.close("all")


def test_a_kept_figure_draws_each_robot_as_a_figure_of_its_own_would(tmp_path):
    """One figure is kept per thread and drawn over, robot after robot: the pixels are those
    of a fresh figure's, the setpoint's line gone for a program and back after it, and the
    limits each robot's own."""
    import matplotlib.image

    from run.plots import PNG, plot_robot

    followed, program = series(np.full(11, 0.1)), series(np.full(11, np.nan))
    program["left_rpm"] = np.linspace(-40.0, 90.0, 11)  # other limits than the last robot's
    for k, (rid, drawn) in enumerate([(1, followed), (2, program), (3, followed)]):
        plot_robot(tmp_path / f"kept{k}.png", rid, drawn)
        robot_figure(rid, drawn).savefig(tmp_path / f"fresh{k}.png", dpi=100, pil_kwargs=PNG)
        kept, fresh = (matplotlib.image.imread(tmp_path / f"{name}{k}.png") for name in ("kept", "fresh"))
        assert kept.shape == fresh.shape == (800, 900, 4) and np.array_equal(kept, fresh), f"robot {rid}"


@pytest.mark.parametrize("robots", [1, 4, 8, 9])
def test_the_table_s_fixed_margins_hold_its_labels_and_legend_apart_on_the_figure(robots):
    """The table's plot is laid out once, with no measuring draw: its title, tick labels, axis
    labels and, up to eight robots, the legend's rows each lie on the figure and overlap no
    other; past eight robots there is no legend."""
    from run.plots import table_figure
    from stack.config import load_config
    from stack.geometry import obstacle_outline

    config = load_config("four_robots")
    routes = {rid: np.array([[0.1 + 0.1 * rid, 0.1], [0.1 + 0.1 * rid, 0.7]]) for rid in range(1, robots + 1)}
    fig = table_figure(config, [obstacle_outline(o) for o in config.scenario.obstacles], None, routes, routes)
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
    fig.draw(renderer)
    (ax,) = fig.axes

    def ticks(axis):  # the axis's tick labels, its own label left out
        axis.label.set_visible(False)
        box = axis.get_tightbbox(renderer)
        axis.label.set_visible(True)
        return box

    boxes = {
        "title": ax.title.get_window_extent(renderer),
        "x label": ax.xaxis.label.get_window_extent(renderer),
        "y label": ax.yaxis.label.get_window_extent(renderer),
        "x ticks": ticks(ax.xaxis),
        "y ticks": ticks(ax.yaxis),
    }
    assert (len(fig.legends) == 1) == (robots <= 8)
    if fig.legends:
        boxes["legend"] = fig.legends[0].get_window_extent(renderer)
    whole = fig.bbox
    for name, box in boxes.items():
        assert whole.x0 <= box.x0 and box.x1 <= whole.x1 and whole.y0 <= box.y0 and box.y1 <= whole.y1, name
    apart = [("legend", "x label"), ("legend", "x ticks"), ("x label", "x ticks"), ("y label", "y ticks")]
    for a, b in apart:
        if a in boxes and b in boxes:
            assert not boxes[a].overlaps(boxes[b]), (a, b, boxes[a], boxes[b])
