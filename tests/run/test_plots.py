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
