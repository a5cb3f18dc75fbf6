"""The stack's own parts: perception, planning, control, safety and the loop's timing, and
the table of the backends' settings.

Each plug-in point's table holds the settings every entry shares (``[planner]``,
``[control]``, ``[safety]``) and, as its sub-tables, each entry's own
(``[planner.rrtstar]``, ``[control.pid]``, ``[safety.circle_rules]``, ``[backend.twin]``),
checked against the model the entry registered (:mod:`stack.config.plugin_tables`).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from stack.config.base import ConfigModel, NonNegative, PluginTable, Positive, Probability, Selects


class PerceptionConfig(ConfigModel):
    """How frames become robot poses and the obstacle map (both backends)."""

    corner_refinement: Literal["edges", "subpix", "none"] = "edges"
    """Marker corners from lines fitted to the marker's outer edges (most precise),
    OpenCV's sub-pixel corner search, or the detector's raw corners."""
    fixed_homography: tuple[tuple[float, float, float], ...] | None = None
    """3 x 3 pixel -> table metres homography to use instead of the reference markers."""
    calibration_hold_s: Positive = 10.0
    """Keep the last good calibration this long while the reference markers are hidden [s]."""
    lost_after_s: Positive = 0.5
    """A robot unseen for this long is reported lost [s]."""
    track_window_m: Annotated[float, Field(gt=0, le=1)] = 0.07
    """Half-size of the window searched around a robot's last pose in tracking mode [m]."""
    full_search_every: Annotated[int, Field(ge=1, le=10_000)] = 30
    """In tracking mode, search the whole frame every this many frames (new robots)."""
    opencv_threads: Annotated[int, Field(ge=0, le=256)] = 1
    """Threads OpenCV may use, for the whole process, set when perception starts. The
    loop's per-frame calls work on windows a few dozen pixels wide, where waking
    worker threads costs more than they save (single-threaded, the camera-fed loop
    runs about 13 % faster on two cores); 0 leaves OpenCV its own choice."""
    obstacle_threshold: Annotated[int, Field(ge=0, le=255)] | None = None
    """Grey level below which the table is an obstacle; None: Otsu's threshold per frame."""
    min_obstacle_area_m2: Positive = 2e-5
    """Dark regions smaller than this are noise, not obstacles [m^2]."""
    robot_mask_margin_m: NonNegative = 0.006
    """Extra band around a detected robot's body that is not searched for obstacles [m]."""
    grid_resolution_m: Annotated[float, Field(ge=0.0005, le=0.05)] = 0.002
    """Cell size of the occupancy grid [m]."""
    guard_margin_m: NonNegative = 0.0
    """Guard band beyond the robot radius (half the body diagonal) [m]."""


class PlannerConfig(PluginTable):
    """Route planning, whichever planner grows the tree: the budget every tree search takes and
    the post-processing every route gets; each planner's own settings are its table
    (``[planner.rrtstar]``, ``[planner.informed]``; :mod:`stack.planning.registry`). The
    reference system's parameters were N 1000, epsilon and R 100 px."""

    planner: Annotated[str, Selects("planner")] = "informed"
    """A name from the planner registry (:mod:`stack.planning.registry`)."""
    nodes: Annotated[int, Field(ge=2, le=200_000)] = 3000
    """N: the tree stops growing at this many nodes."""
    epsilon_m: Annotated[float, Field(gt=0, le=2)] = 0.10
    """Longest edge the tree grows by [m]."""
    goal_bias: Probability = 0.05
    """Fraction of samples taken at the goal."""
    time_limit_s: Annotated[float, Field(gt=0, le=3600)] | None = None
    """Stop growing after this long even below N nodes [s]. None: only N counts, and the
    same seed gives the same route on any machine."""
    max_iterations: Annotated[int, Field(ge=1, le=100_000_000)] | None = None
    """Stop after this many samples (None: 50 per node of N)."""
    shortcut: bool = True
    """Shorten the route by straight cuts between points along it (never through the guard band)."""
    smooth: bool = False
    """Round the route's corners (Chaikin) where that stays clear of the guard band."""


class ControlConfig(PluginTable):
    """Route following, whichever controller follows: each controller's own settings are its
    table (``[control.pid]``, ``[control.ik]``; :mod:`stack.control.registry`)."""

    controller: Annotated[str, Selects("control")] = "pid"
    """A name from the controller registry (:mod:`stack.control.registry`)."""
    waypoint_radius_m: Positive = 0.01
    """A waypoint counts as reached within this distance."""
    goal_tolerance_m: Positive = 0.01
    """The goal counts as reached within this distance."""


class TimingConfig(ConfigModel):
    """The table's timing chain: how old a pose is when the stack uses it, how often poses
    come, how often the loop runs. The defaults are the ideal (every frame, at once, one
    iteration per frame); ``configs/profiles/reference_table.toml`` sets the reference's."""

    pose_latency_s: NonNegative = 0.0
    """From a frame's exposure to its pose reaching the stack (capture, transfer,
    perception) [s]: the twin delays its frames by it; on the table, the camera dates each
    frame this much before its arrival (``arena twin fit`` measures it)."""
    perception_rate_hz: Annotated[float, Field(gt=0, le=1000)] | None = None
    """The twin: poses per second the stack gets; each is the newest camera frame at the time
    (None: every frame) [Hz]."""
    control_period_s: Annotated[float, Field(ge=0.001, le=1)] | None = None
    """The loop's own period, between pose updates (None: one iteration per pose update) [s]."""
    pose_prediction: Literal["none", "now", "wheels"] = "wheels"
    """What the controllers steer on (:mod:`stack.runtime.prediction`): "none", each pose as
    measured; "now" (with a control period), each moved from its exposure to now by the (v, w)
    commanded since; "wheels", each moved on to when the command sent now reaches the
    robot's wheels (the radio's delay, measured from its delivery statuses), through the commands on their way
    and the motors' lag (``robot.motor_time_constant_s``): no dead time in the heading loop."""


class SafetyConfig(PluginTable):
    """What every filter shares, whichever keeps the robots apart: the watchdogs, the manual
    drive's dead man and the replanner's clearance; each filter's own settings are its table
    (``[safety.circle_rules]``: the circles, the gap rule, when to replan;
    :mod:`stack.safety.registry`)."""

    filter: Annotated[str, Selects("safety")] = "circle_rules"
    """A name from the safety-filter registry (:mod:`stack.safety.registry`): "circle_rules"
    (the reference's collision monitor) or "watchdogs" (stale poses and radio only)."""
    pass_clearance_m: NonNegative = 0.01
    """A replanned route passes the robots it goes round this far outside the gap rule's
    lane (two body radii), so that the rule does not stop it on the way [m]."""
    pose_timeout_s: Annotated[float, Field(gt=0, le=60)] = 0.5
    """A robot whose pose is older than this is stopped [s]."""
    camera_timeout_s: Annotated[float, Field(gt=0, le=60)] = 1.0
    """The whole fleet stops when no frame arrived for this long [s]."""
    manual_timeout_s: Annotated[float, Field(gt=0, le=60)] = 0.5
    """Dead-man: a manual drive command holds for this long [s]."""


class BackendTables(PluginTable):
    """Each backend's own settings, as its table (``[backend.twin]``, ``[backend.hardware]``),
    checked against the model its backend declares (``run/backends.py``); which backend a run
    opens is the run's choice (``arena run --backend``), not the config's."""
