"""Typed configuration tree of the arena.

Every value is in SI units unless its name says otherwise (``*_deg``,
``*_px``, ``*_rpm``). The world frame has its origin at the table's lower-left
corner, x along the long side, y along the short side, headings counter-
clockwise from +x.

The models only check types and single-value ranges; checks that need more
than one value (an obstacle off the table, a robot id used twice) or a
registry (a planner's name) live in :mod:`stack.config.checks`, so that every
error can name its file and key and the models import no plug-in's registry.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal, TypeVar

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, model_validator

Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
Probability = Annotated[float, Field(ge=0, le=1)]
Point = tuple[float, float]
S = TypeVar("S", bound="PluginSettings")


class _Model(BaseModel):
    """Base: frozen, unknown keys refused, no silent type coercion."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class PluginSettings(_Model):
    """Base of a plug-in's own settings (``[control.pid]``, ``[safety.circle_rules]``): a
    plug-in declares its model as ``settings_model`` on its class, and the config checks
    each such table against the model of the registry entry it is named after."""


class _WithPlugins(_Model):
    """A table whose sub-tables, each named after an entry of its registry, are that
    plug-in's settings; :mod:`stack.config.checks` validates them against the plug-in's
    model, and refuses any other key as strictly as every table."""

    model_config = ConfigDict(extra="allow", frozen=True, strict=True, allow_inf_nan=False)

    def settings(self, model: type[S], name: str) -> S:
        """The settings of the plug-in ``name``: its table, over ``model``'s defaults."""
        section = (self.model_extra or {}).get(name, {})
        return model.model_validate(section)

    def sections(self) -> dict[str, object]:
        """The plug-in tables the config gave, by name (unchecked)."""
        return dict(self.model_extra or {})


class TableConfig(_Model):
    width_m: Annotated[float, Field(gt=0, le=10)] = 1.20
    """Table extent along x [m]."""
    height_m: Annotated[float, Field(gt=0, le=10)] = 0.80
    """Table extent along y [m]."""
    wall_thickness_m: Positive = 0.02
    """Thickness of the twin's border walls, outside the table [m]."""


class MarkerLayout(_Model):
    """Where the ArUco markers sit: the contract between renderer and perception."""

    dictionary: Literal["DICT_ARUCO_ORIGINAL"] = "DICT_ARUCO_ORIGINAL"
    """The ArUco dictionary of every marker, as OpenCV names it."""
    robot_marker_m: Positive = 0.04
    """Side of each robot's marker, centred on its reference point [m]."""
    reference_ids: tuple[int, int, int, int] = (100, 101, 102, 103)
    """Reference markers at the lower-left, lower-right, upper-right, upper-left corners."""
    reference_marker_m: Positive = 0.04
    """Side of each reference marker [m]."""
    reference_inset_m: Positive = 0.03
    """Distance of each reference marker centre from its table corner, along x and y [m]."""


class CameraConfig(_Model):
    """An overhead pinhole camera looking down on the table centre."""

    width_px: Annotated[int, Field(gt=0, le=8192)] = 1280
    """Frame width [px]."""
    height_px: Annotated[int, Field(gt=0, le=8192)] = 720
    """Frame height [px]."""
    fps: Annotated[float, Field(gt=0, le=1000)] = 30.0
    """Frames per second the camera delivers [Hz]."""
    height_m: Annotated[float, Field(gt=0, le=10)] = 1.0
    """Height of the optical centre above the table [m]."""
    px_per_m: Annotated[float, Field(gt=0, le=20_000)] = 800.0
    """Image scale at the table centre [px/m] of a camera without a measured focal length:
    its focal length is then px_per_m * height_m (``fx`` overrides)."""
    center_xy_m: Point = (0.60, 0.40)
    """Table point under the optical axis before tilt [m]."""
    roll_deg: float = 0.0
    """Rotation of the image about the optical axis [deg]."""
    tilt_x_deg: float = 0.0
    """Tilt of the optical axis about the table x axis [deg]."""
    tilt_y_deg: float = 0.0
    """Tilt of the optical axis about the table y axis [deg]."""
    fx: Annotated[float, Field(gt=0, le=100_000)] | None = None
    """Focal length along image x [px], as ``arena calibrate camera`` measures it; unset:
    ``px_per_m * height_m``."""
    fy: Annotated[float, Field(gt=0, le=100_000)] | None = None
    """Focal length along image y [px]; unset: the same as along x."""
    cx: float | None = None
    """Principal point, image x [px] (pixel centres at integers); unset: the image centre."""
    cy: float | None = None
    """Principal point, image y [px]; unset: the image centre."""
    k1: float = 0.0
    """First radial distortion coefficient (OpenCV's model: k1, k2, p1, p2, k3)."""
    k2: float = 0.0
    """Second radial distortion coefficient."""
    p1: float = 0.0
    """First tangential distortion coefficient."""
    p2: float = 0.0
    """Second tangential distortion coefficient."""
    k3: float = 0.0
    """Third radial distortion coefficient."""
    color: bool = False
    """Deliver BGR frames (True) or single-channel grey frames (False)."""

    def focal_px(self) -> tuple[float, float]:
        """The focal lengths (fx, fy) [px]: measured, or derived from the table's scale."""
        fx = self.fx if self.fx is not None else self.px_per_m * self.height_m
        return fx, self.fy if self.fy is not None else fx

    def principal_point_px(self) -> tuple[float, float]:
        """The principal point (cx, cy) [px], the image centre where unset."""
        cx = self.cx if self.cx is not None else (self.width_px - 1) / 2
        return cx, self.cy if self.cy is not None else (self.height_px - 1) / 2

    def scale_px_per_m(self) -> float:
        """The image scale at the table for sizes in pixels (patches, smears) [px/m]."""
        return sum(self.focal_px()) / 2 / self.height_m


class CameraEffects(_Model):
    """Image degradations of the synthetic camera; all off by default."""

    noise_std: NonNegative = 0.0
    """Standard deviation of additive sensor noise [grey levels]."""
    blur_sigma_px: NonNegative = 0.0
    """Gaussian blur of the whole frame (defocus) [px]."""
    motion_blur: bool = False
    """Smear moving robots along their velocity over the exposure time."""
    exposure_s: Annotated[float, Field(gt=0, le=1)] = 0.016
    """Exposure time a moving robot is smeared over (``motion_blur``) [s]."""
    lighting_falloff: Probability = 0.0
    """Brightness lost at the frame corners relative to the centre (0..1)."""
    drop_prob: Probability = 0.0
    """Probability that a frame is dropped."""
    jpeg_quality: Annotated[int, Field(ge=1, le=100)] | None = None
    """Compress each frame as a camera's MJPEG stream does, at this JPEG quality (1..100;
    unset: frames arrive as rendered)."""


class SceneLook(_Model):
    """Grey levels of the rendered scene (0 black .. 255 white)."""

    floor: Annotated[int, Field(ge=0, le=255)] = 70
    """The floor around the table."""
    table: Annotated[int, Field(ge=0, le=255)] = 205
    """The table's surface."""
    obstacle: Annotated[int, Field(ge=0, le=255)] = 35
    """Obstacles on the table."""
    robot_body: Annotated[int, Field(ge=0, le=255)] = 45
    """A robot's body around its marker's paper."""
    paper: Annotated[int, Field(ge=0, le=255)] = 235
    """The white paper markers are printed on."""


class BatteryConfig(_Model):
    full_v: Positive = 4.2
    """Cell voltage when full [V]."""
    empty_v: Positive = 3.6
    """Cell voltage when empty [V]."""
    capacity_mah: Positive = 400.0
    """Charge of a full battery [mAh]."""
    idle_current_a: NonNegative = 0.08
    """Current drawn by the board and radio [A]."""
    motor_current_a: NonNegative = 0.25
    """Current drawn by one motor at full speed [A], proportional to |speed|."""
    initial_soc: Probability = 1.0
    """State of charge at the start of a run (0 empty .. 1 full)."""


class FirmwareConfig(_Model):
    """The reference robot's firmware and board (``[robot.firmware]``): ``make firmware`` bakes
    these into the firmware's header (``python -m hardware.firmware_constants``); the host and
    the twin do not read them."""

    xbee_baud: Annotated[int, Field(ge=1200, le=250_000)] = 38400
    """Serial speed between the board and its XBee (the router's BD); the 8 MHz clock must
    make it within 2.5 % (9600, 19200, 38400) [baud]."""
    gear_ratio: Positive = 100.0
    """Motor turns per wheel turn."""
    encoder_counts_per_motor_rev: Annotated[int, Field(gt=0)] = 12
    """Quadrature edges (both channels, both edges) per motor shaft turn."""
    pid_rate_hz: Annotated[int, Field(ge=20, le=1000)] = 100
    """Rate of the wheel-speed loop and of the watchdog's clock [Hz]."""
    pid_kp: NonNegative = 0.01
    """Proportional gain [duty / RPM]."""
    pid_ki: NonNegative = 0.2
    """Integral gain [duty / (RPM s)]."""
    pid_kd: NonNegative = 0.0
    """Derivative gain, on the measured speed [duty s / RPM]."""
    pid_integral_limit: Annotated[float, Field(gt=0, le=1)] = 0.5
    """Largest share of the duty the integral may hold [duty]."""
    motor_rated_rpm: Positive = 150.0
    """Wheel speed at full duty and ``motor_rated_v`` [RPM]."""
    motor_rated_v: Positive = 4.5
    """[V]"""
    adc_reference_v: Positive = 3.3
    """The ADC's reference, the board's regulated supply (AVCC) [V]."""
    battery_divider: Annotated[float, Field(gt=0, le=1)] = 0.5
    """Voltage at the ADC pin over the cell's voltage."""


class RobotUnit(_Model):
    """One robot as built, where it differs from the fleet's nominal robot (``[robot.units.<id>]``):
    the twin builds that robot so, and ``arena sysid`` measures it."""

    wheel_radius_m: tuple[Positive, Positive] | None = None
    """(left, right) wheel radii [m]; unset: ``robot.wheel_radius_m``, or drawn
    (``robot.wheel_radius_spread``)."""
    motor_gain: tuple[Positive, Positive] | None = None
    """(left, right): the fraction of a speed setpoint each wheel's motor reaches; unset: 1, or
    drawn (``robot.motor_gain_spread``)."""


class RobotConfig(_Model):
    """Geometry and limits shared by every robot of the fleet."""

    body_size_m: Positive = 0.06
    """Side of the square body [m]."""
    mass_kg: Positive = 0.12
    """A robot's mass, for the twin's physics [kg]."""
    wheel_radius_m: Positive = 0.016
    """[m]"""
    wheel_base_m: Positive = 0.05
    """Separation of the two wheels [m]."""
    max_wheel_rpm: Annotated[float, Field(gt=0, le=10_000)] = 150.0
    """Fastest wheel speed; a faster command scales both wheels down, keeping the curvature [RPM]."""
    motor_time_constant_s: NonNegative = 0.05
    """First-order lag of the on-board wheel-speed loop; 0 means none [s]."""
    motor_dead_band_rpm: NonNegative = 0.0
    """The twin: a wheel setpoint smaller than this does not turn the wheel (the motor's
    static friction and the on-board loop's resolution) [RPM]."""
    wheel_slip: Annotated[float, Field(ge=0, lt=1)] = 0.0
    """The twin: fraction of a wheel's speed lost to slip on the table."""
    traction_force_n: Positive = 1.0
    """Largest force the wheels can push with before slipping [N]."""
    control_offset_m: Positive = 0.03
    """Offset of the inverse-kinematics control point ahead of the axle [m]."""
    marker_paper_m: Positive = 0.05
    """Side of the white paper square the marker is printed on [m]."""
    firmware_watchdog_s: Positive = 0.5
    """A robot stops by itself when no command arrived for this long [s]."""
    battery: BatteryConfig = BatteryConfig()
    firmware: FirmwareConfig = FirmwareConfig()
    wheel_radius_spread: Annotated[float, Field(ge=0, le=0.2)] = 0.0
    """The twin: relative standard deviation of a wheel's radius across the fleet (wheels cut
    and tyres worn unequally); each wheel's is drawn from the run's seed unless ``units`` sets it."""
    motor_gain_spread: Annotated[float, Field(ge=0, le=0.5)] = 0.0
    """The twin: relative standard deviation of a motor's gain across the fleet (motors and
    their speed loops differ); drawn per wheel from the run's seed unless ``units`` sets it."""
    units: dict[str, RobotUnit] = {}
    """Robot id -> how that robot is built, where it is not the nominal robot."""


class RadioConfig(_Model):
    """The radio link; the twin simulates it, the hardware backend drives an XBee."""

    frame_spacing_s: NonNegative = 0.010
    """Pause between two transmissions of the coordinator [s]."""
    latency_s: NonNegative = 0.004
    """Time from the start of a transmission to its delivery [s]."""
    latency_jitter_s: NonNegative = 0.002
    """Uniform extra delay in [0, jitter] [s]."""
    loss_prob: Probability = 0.0
    """Probability that a frame is lost (its delivery status then says so)."""
    addresses: dict[str, str] = {}
    """Robot id -> its XBee's 64-bit address as 16 hex digits (hardware backend)."""
    api_mode: Literal["api", "escaped"] = "api"
    """The coordinator's API mode (its AP register: 1 plain, 2 escaped); checked when the port opens."""
    baud: Annotated[int, Field(ge=1200, le=4_000_000)] = 115200
    """Serial speed to the coordinator (9600 does not carry four robots at 20 Hz)."""
    status_timeout_s: Annotated[float, Field(gt=0, le=5)] = 0.2
    """How long the XBee radio waits for a frame's transmit status before it counts the frame
    lost and sends the next. Frames go one after another, so a wait as long as the firmware's
    watchdog stops every robot: keep it well below ``robot.firmware_watchdog_s`` [s]."""
    unreachable_after: Annotated[int, Field(ge=1, le=1000)] = 5
    """A robot whose frames failed this many times in a row is reported unreachable."""


class PhysicsConfig(_Model):
    step_s: Annotated[float, Field(ge=1e-5, le=0.1)] = 1.0 / 240.0
    """Fixed physics step [s]; camera, radio and control events fall on step boundaries."""
    iterations: Annotated[int, Field(gt=0, le=1000)] = 10
    """Constraint solver iterations per step."""
    collision_slop_m: Positive = 1e-3
    """Overlap pymunk allows before pushing shapes apart [m]."""
    env_substeps: Annotated[int, Field(ge=1, le=1000)] = 4
    """Physics steps per step of the gymnasium and PettingZoo environments."""


class PerceptionConfig(_Model):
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


class PlannerConfig(_Model):
    """Route planning; the reference system's parameters were N 1000, epsilon and R 100 px."""

    planner: str = "informed"
    """A name from the planner registry (:mod:`stack.planning.registry`)."""
    nodes: Annotated[int, Field(ge=2, le=200_000)] = 3000
    """N: the tree stops growing at this many nodes."""
    epsilon_m: Annotated[float, Field(gt=0, le=2)] = 0.10
    """Longest edge the tree grows by [m]."""
    radius_m: Annotated[float, Field(gt=0, le=2)] = 0.20
    """R: rewiring radius [m] (unless shrinking_radius)."""
    shrinking_radius: bool = False
    """Use Karaman and Frazzoli's radius min(gamma sqrt(log n / n), epsilon) instead of R."""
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


class ControlConfig(_WithPlugins):
    """Route following, whichever controller follows: each controller's own settings are its
    table (``[control.pid]``, ``[control.ik]``; :mod:`stack.control.registry`)."""

    controller: str = "pid"
    """A name from the controller registry (:mod:`stack.control.registry`)."""
    waypoint_radius_m: Positive = 0.01
    """A waypoint counts as reached within this distance."""
    goal_tolerance_m: Positive = 0.01
    """The goal counts as reached within this distance."""


class TimingConfig(_Model):
    """The table's timing chain: how old a pose is when the stack uses it, how often poses
    come, how often the loop runs. The defaults are the ideal (every frame, at once, one
    iteration per frame); ``configs/profiles/reference_table.toml`` sets the reference's."""

    pose_latency_s: NonNegative = 0.0
    """The twin: from a frame's exposure to its pose reaching the stack (capture, transfer,
    perception) [s]."""
    perception_rate_hz: Annotated[float, Field(gt=0, le=1000)] | None = None
    """The twin: poses per second the stack gets; each is the newest camera frame at the time
    (None: every frame) [Hz]."""
    control_period_s: Annotated[float, Field(ge=0.001, le=1)] | None = None
    """The loop's own period, between pose updates (None: one iteration per pose update) [s]."""
    predict_poses: bool = False
    """With a control period: move each pose forward from its exposure to now by the (v, w)
    commanded since, instead of using it as it is."""


class SafetyConfig(_WithPlugins):
    """What happens when robots meet, whichever filter keeps them apart, and the watchdogs:
    each filter's own settings are its table (``[safety.circle_rules]``;
    :mod:`stack.safety.registry`)."""

    filter: str = "circle_rules"
    """A name from the safety-filter registry (:mod:`stack.safety.registry`): "circle_rules"
    (the reference's collision monitor) or "watchdogs" (stale poses and radio only)."""
    min_gap_m: Positive = 0.02
    """A robot never drives on towards another robot whose body is closer than this [m]."""
    replan_after_s: Annotated[float, Field(gt=0, le=3600)] = 3.0
    """A robot held longer than this replans around the robots that hold it [s]."""
    pass_clearance_m: NonNegative = 0.01
    """A replanned route passes the robots it goes round this far outside the gap rule's
    lane (two body radii), so that the rule does not stop it on the way [m]."""
    pose_timeout_s: Annotated[float, Field(gt=0, le=60)] = 0.5
    """A robot whose pose is older than this is stopped [s]."""
    camera_timeout_s: Annotated[float, Field(gt=0, le=60)] = 1.0
    """The whole fleet stops when no frame arrived for this long [s]."""
    manual_timeout_s: Annotated[float, Field(gt=0, le=60)] = 0.5
    """Dead-man: a manual drive command holds for this long [s]."""


def _ordered(span: tuple[float, float]) -> tuple[float, float]:
    if span[0] > span[1]:
        raise ValueError(f"a range [low, high] with low {span[0]} above high {span[1]}")
    return span


Span = Annotated[tuple[NonNegative, NonNegative], AfterValidator(_ordered)]
"""[low, high]: each episode draws a value uniformly in it."""


class FaultConfig(_Model):
    """The twin: faults injected into a run (``arena soak``), drawn anew for every seed; all
    off by default. Windows (stalls, occlusions, latency spikes) come as a Poisson process
    at the given rate, each lasting a duration drawn from its span."""

    frame_drop_prob: Annotated[Span, AfterValidator(lambda s: _at_most(s, 1.0))] = (0.0, 0.0)
    """Probability that a frame is dropped, drawn per episode (on top of ``effects.drop_prob``)."""
    stalls_per_min: Annotated[float, Field(ge=0, le=60)] = 0.0
    """The camera delivers nothing for a while (a USB hiccup, a busy host)."""
    stall_s: Span = (0.2, 0.8)
    """How long a stall lasts [s]."""
    occlusions_per_min: Annotated[float, Field(ge=0, le=60)] = 0.0
    """Per robot: its marker is hidden (a hand, a cable, glare)."""
    occlusion_s: Span = (0.2, 1.5)
    """How long an occlusion lasts [s]."""
    radio_loss_prob: Annotated[Span, AfterValidator(lambda s: _at_most(s, 0.5))] = (0.0, 0.0)
    """Probability that a radio frame is lost, drawn per episode (instead of ``radio.loss_prob``
    when the high end is above 0)."""
    latency_spikes_per_min: Annotated[float, Field(ge=0, le=60)] = 0.0
    """Radio frames are late for a while (a busy channel, retries)."""
    latency_spike_s: Span = (0.1, 0.5)
    """How long a latency spike lasts [s]."""
    latency_spike_extra_s: Span = (0.05, 0.3)
    """Delay added to every frame sent during a spike [s]."""
    wheel_slip: Annotated[Span, AfterValidator(lambda s: _at_most(s, 0.9))] = (0.0, 0.0)
    """Fraction of the wheels' speed lost to slip, drawn per episode (instead of
    ``robot.wheel_slip`` when the high end is above 0)."""
    battery_sag: Annotated[Span, AfterValidator(lambda s: _at_most(s, 0.9))] = (0.0, 0.0)
    """Per robot: fraction of the motors' voltage lost to a sagging battery (the wheels turn
    that much slower, the battery reads that much of its range lower), drawn per episode."""


def _at_most(span: tuple[float, float], limit: float) -> tuple[float, float]:
    if span[1] > limit:
        raise ValueError(f"a range [low, high] with high {span[1]} above {limit}")
    return span


class CircleObstacle(_Model):
    kind: Literal["circle"]
    center_m: Point
    """[m]"""
    radius_m: Positive
    """[m]"""


class RectObstacle(_Model):
    kind: Literal["rect"]
    center_m: Point
    """[m]"""
    size_m: tuple[Positive, Positive]
    """Extent along its own x and y [m]."""
    angle_deg: float = 0.0
    """Rotation counter-clockwise from the table's x axis [deg]."""


class PolygonObstacle(_Model):
    kind: Literal["polygon"]
    points_m: Annotated[list[Point], Field(min_length=3)]
    """Outline in order, convex or concave, not self-intersecting [m]."""


Obstacle = Annotated[CircleObstacle | RectObstacle | PolygonObstacle, Field(discriminator="kind")]


class RobotPlacement(_Model):
    """One robot of a scenario: its id (= its marker id), start pose and goal."""

    id: Annotated[int, Field(ge=0, le=1023)]
    """The robot's id and its marker's id in the dictionary."""
    start_xy_m: Point
    """Where the robot starts (the twin puts it there; the table's robot is found there) [m]."""
    start_heading_deg: float = 0.0
    """Its heading at the start, counter-clockwise from +x [deg]."""
    goal_xy_m: Point | None = None
    """Where it is sent; not set: it has no goal and stays [m]."""


class AntipodalSwap(_Model):
    """Robots evenly round a circle, each facing its centre and sent to the point opposite:
    the standard test of multi-robot safety, every route through the centre at once."""

    robots: Annotated[int, Field(ge=2, le=1000)]
    """How many; their ids run up from ``first_id``, the first at the circle's +x point,
    the others counter-clockwise."""
    radius_m: Positive
    """The circle's radius [m]."""
    centre_xy_m: Point
    """Its centre [m]."""
    first_id: Annotated[int, Field(ge=0, le=1023)] = 1
    """The first robot's id (= its marker's)."""

    def placements(self) -> list[RobotPlacement]:
        """The robots, as ``[[scenario.robots]]`` would list them."""
        cx, cy = self.centre_xy_m
        placed = []
        for k in range(self.robots):
            angle = 2 * math.pi * k / self.robots
            # to a tenth of a millimetre, as a written-out scenario would give them
            x = round(cx + self.radius_m * math.cos(angle), 4)
            y = round(cy + self.radius_m * math.sin(angle), 4)
            placed.append(
                RobotPlacement(
                    id=self.first_id + k,
                    start_xy_m=(x, y),
                    start_heading_deg=round(math.degrees(angle) - 180.0 if k else 180.0, 4),
                    goal_xy_m=(round(2 * cx - x, 4), round(2 * cy - y, 4)),
                )
            )
        return placed


class Scenario(_Model):
    name: str = "unnamed"
    """The scenario's name, in run folders and summaries."""
    description: str = ""
    """One line saying what it is for."""
    robots: list[RobotPlacement] = []
    antipodal: AntipodalSwap | None = None
    """Instead of ``robots``: the robots of an antipodal swap (``[scenario.antipodal]``),
    listed in ``robots`` once loaded."""
    obstacles: list[Obstacle] = []

    @model_validator(mode="after")
    def _place_antipodal(self) -> Scenario:
        """A ``[scenario.antipodal]`` table becomes the robots it describes."""
        if self.antipodal is None:
            return self
        if self.robots:
            raise ValueError("give scenario.robots or scenario.antipodal, not both")
        # the robots replace the table that described them, so the config saved with a run
        # (and loaded again) lists them as any scenario would
        return self.model_copy(update={"robots": self.antipodal.placements(), "antipodal": None})


class ArenaConfig(_Model):
    """The whole tree: one file (with its includes) loads into one of these."""

    table: TableConfig = TableConfig()
    markers: MarkerLayout = MarkerLayout()
    camera: CameraConfig = CameraConfig()
    effects: CameraEffects = CameraEffects()
    look: SceneLook = SceneLook()
    robot: RobotConfig = RobotConfig()
    radio: RadioConfig = RadioConfig()
    physics: PhysicsConfig = PhysicsConfig()
    perception: PerceptionConfig = PerceptionConfig()
    planner: PlannerConfig = PlannerConfig()
    control: ControlConfig = ControlConfig()
    safety: SafetyConfig = SafetyConfig()
    timing: TimingConfig = TimingConfig()
    faults: FaultConfig = FaultConfig()
    scenario: Scenario = Scenario()
