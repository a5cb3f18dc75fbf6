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
