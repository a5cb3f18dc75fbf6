"""The pymunk model of the table: border walls, static obstacles, robot bodies.

Each robot is a dynamic body pulled by a kinematic "control body" through a
PivotJoint and a GearJoint with their position correction switched off
(pymunk's top-down ``tank`` pattern). Every physics step the control bodies
take the velocity the differential-drive model gives for the current wheel
speeds, and the joints' force limits play the wheels' traction: a free robot
follows the kinematics exactly, a blocked one stalls against the obstacle or
pushes the other robot, and nothing passes through anything (a kinematic body
driven straight would pass through static walls).

Wheel speeds follow the on-board speed loop as a first-order lag towards the
last commanded setpoint; the firmware watchdog zeroes the setpoint when no
command arrived for ``firmware_watchdog_s``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pymunk
import pymunk.autogeometry
import pymunk.batch as pb

from stack.config.schema import ArenaConfig, CircleObstacle, Obstacle, RobotPlacement
from stack.geometry import obstacle_outline
from stack.kinematics import RPM_TO_RAD_S, DiffDrive
from twin.battery import BatteryModel
from twin.contacts import ContactLog, ContactPart
from twin.drive_kernel import drive_control_bodies, read_state, wheel_setpoints
from twin.robot_units import build_fleet
from twin.settings import twin_settings

ROBOT, OBSTACLE, WALL = 1, 2, 3
"""pymunk collision types."""
BATTERY_SLICE_S = 0.1

_FIELDS = pb.BodyFields.ANGLE | pb.BodyFields.VELOCITY | pb.BodyFields.ANGULAR_VELOCITY
_LAYOUT = pb.get_body_layout(_FIELDS)
_ANGLE = _LAYOUT[pb.BodyFields.ANGLE][0]
_VEL = _LAYOUT[pb.BodyFields.VELOCITY][0]
_ANGVEL = _LAYOUT[pb.BodyFields.ANGULAR_VELOCITY][0]
_STRIDE = _LAYOUT.float_stride
assert _VEL + 2 == _ANGVEL, "velocity and angular velocity must be adjacent in pymunk's batch layout"
_STATE = _FIELDS | pb.BodyFields.POSITION
"""What :meth:`TwinWorld.state` reads of every body at once."""
_STATE_LAYOUT = pb.get_body_layout(_STATE)
_STATE_STRIDE = _STATE_LAYOUT.float_stride
_POSITION = _STATE_LAYOUT[pb.BodyFields.POSITION][0]
_STATE_COLUMNS = np.array(
    [
        _POSITION,
        _POSITION + 1,
        _STATE_LAYOUT[pb.BodyFields.ANGLE][0],
        _STATE_LAYOUT[pb.BodyFields.VELOCITY][0],
        _STATE_LAYOUT[pb.BodyFields.VELOCITY][0] + 1,
        _STATE_LAYOUT[pb.BodyFields.ANGULAR_VELOCITY][0],
    ],
    dtype=np.int64,
)
"""x, y, angle, vx, vy, angular rate."""


class TwinWorld:
    """Physics of the table and the fleet, advanced in fixed steps.

    Robots are indexed 0..N-1 in the order of ``placements``; ``ids`` maps an
    index to the robot's id (= its marker id).
    """

    def __init__(
        self,
        config: ArenaConfig,
        placements: Sequence[RobotPlacement] | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        """``rng`` draws how each robot is built (:mod:`twin.robot_units`) where the config
        spreads its wheels or motors."""
        self.config = config
        placements = list(config.scenario.robots if placements is None else placements)
        robot = config.robot
        self.drive = DiffDrive.from_config(robot)
        settings = twin_settings(config)
        self._robot_build = settings.robot
        """How the twin builds each robot's body (``[backend.twin.robot]``)."""
        self.step_s = settings.physics.step_s
        self.steps = 0
        self.ids = np.array([p.id for p in placements], dtype=int)
        self._index_of = {int(rid): i for i, rid in enumerate(self.ids)}
        n = len(placements)

        self.space = pymunk.Space()
        self.space.iterations = settings.physics.iterations
        self.space.collision_slop = settings.physics.collision_slop_m
        self.contacts = ContactLog(clock=lambda: self.time_s)
        self._build_walls()
        self._obstacle_shapes: list[list[pymunk.Shape]] = []
        """Each obstacle's shapes, in the scenario's order."""
        self._build_obstacles()
        self._bodies: list[pymunk.Body] = []
        self._controls: list[pymunk.Body] = []
        for placement in placements:
            self._add_robot(placement)
        self._register_contact_handlers()

        self.wheel_target_rpm = np.zeros((n, 2))
        """Setpoints of the on-board speed loops, (left, right) [RPM]."""
        self.wheel_rpm = np.zeros((n, 2))
        """Actual wheel speeds, (left, right) [RPM]."""
        self.last_command_s = np.full(n, math.inf)
        """When each robot last heard a command; inf until its first one [s]."""
        self._watchdog_due_s = math.inf
        self.watchdog_stops = 0
        """Times the firmware watchdog stopped a robot that was driving (no command in time)."""
        tau = robot.motor_time_constant_s
        self._lag_alpha = 1.0 if tau == 0 else 1.0 - math.exp(-self.step_s / tau)
        self.battery = BatteryModel(robot.battery, n)
        self._undrained_s = 0.0
        self.motor_scale = np.ones(n)
        """Fraction of its setpoint each robot's wheels reach (a sagging battery: below 1)."""
        self.build = build_fleet(
            robot, self._robot_build, [int(i) for i in self.ids], rng or np.random.default_rng(0)
        )
        """Each robot's wheel radii and motor gains."""
        self._radius_ratio = self.build.wheel_radius_m / self.drive.wheel_radius_m
        self._motor_gain = np.ascontiguousarray(self.build.motor_gain, dtype=np.float64)

        self._buffer = pb.Buffer()
        self._state_buffer = pb.Buffer()
        self._robot_rows, self._control_rows = self._batch_rows()
        self._state_read: np.ndarray | None = None
        """This physics step's state (:meth:`state`), read once however often it is asked for."""
        r, base = self.drive.wheel_radius_m, self.drive.wheel_base_m
        half_step = self.step_s / 2
        grip = 1.0 - config.robot.wheel_slip
        self._wheels_to_vwh = (
            grip
            * RPM_TO_RAD_S
            * np.array([[r / 2, -r / base, -r / base * half_step], [r / 2, r / base, r / base * half_step]])
        )
        """(left, right) [RPM] @ this = (v [m/s], w [rad/s], w * step / 2 [rad]), less the
        wheels' slip."""

    # ----------------------------------------------------------------- build
    def _build_walls(self) -> None:
        w, h = self.config.table.width_m, self.config.table.height_m
        t = self.config.table.wall_thickness_m
        r = t / 2
        static = self.space.static_body
        segments = [
            ((-t, -r), (w + t, -r)),
            ((-t, h + r), (w + t, h + r)),
            ((-r, -t), (-r, h + t)),
            ((w + r, -t), (w + r, h + t)),
        ]
        for a, b in segments:
            wall = pymunk.Segment(static, a, b, r)
            wall.collision_type = WALL
            wall.friction = 0.3
            self.contacts.label(wall, ContactPart("wall", -1))
            self.space.add(wall)

    def _build_obstacles(self) -> None:
        for index, obstacle in enumerate(self.config.scenario.obstacles):
            self._obstacle_shapes.append(self._add_obstacle(index, obstacle))

    def add_obstacle(self, obstacle: Obstacle) -> None:
        """Put one more obstacle on the table (an operator lays it down while the twin runs)."""
        scenario = self.config.scenario
        self.config = self.config.model_copy(
            update={"scenario": scenario.model_copy(update={"obstacles": [*scenario.obstacles, obstacle]})}
        )
        self._obstacle_shapes.append(self._add_obstacle(len(scenario.obstacles), obstacle))

    def _add_obstacle(self, index: int, obstacle: Obstacle) -> list[pymunk.Shape]:
        """Obstacle ``index``'s shapes, added to the space."""
        static = self.space.static_body
        if isinstance(obstacle, CircleObstacle):
            shapes: list[pymunk.Shape] = [pymunk.Circle(static, obstacle.radius_m, obstacle.center_m)]
        else:
            outline = [tuple(p) for p in obstacle_outline(obstacle)]
            pieces = pymunk.autogeometry.convex_decomposition(outline + [outline[0]], 1e-6)
            shapes = [pymunk.Poly(static, piece) for piece in pieces]
        for shape in shapes:
            shape.collision_type = OBSTACLE
            shape.friction = 0.3
            self.contacts.label(shape, ContactPart("obstacle", index))
            self.space.add(shape)
        return shapes

    def _add_robot(self, placement: RobotPlacement) -> None:
        robot, build = self.config.robot, self._robot_build
        size = robot.body_size_m
        body = pymunk.Body(build.mass_kg, pymunk.moment_for_box(build.mass_kg, (size, size)))
        body.position = placement.start_xy_m
        body.angle = math.radians(placement.start_heading_deg)
        corner = 0.1 * size
        shape = pymunk.Poly.create_box(body, (size - 2 * corner, size - 2 * corner), corner)
        shape.collision_type = ROBOT
        shape.friction = 0.3
        self.contacts.label(shape, ContactPart("robot", placement.id))

        control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        control.position = body.position
        control.angle = body.angle
        pivot = pymunk.PivotJoint(control, body, (0, 0), (0, 0))
        pivot.max_bias = 0.0
        pivot.max_force = build.traction_force_n
        gear = pymunk.GearJoint(control, body, 0.0, 1.0)
        gear.max_bias = 0.0
        gear.max_force = build.traction_force_n * robot.wheel_base_m / 2
        self.space.add(body, shape, control, pivot, gear)
        self._bodies.append(body)
        self._controls.append(control)

    def _register_contact_handlers(self) -> None:
        for other in (ROBOT, OBSTACLE, WALL):
            self.space.on_collision(ROBOT, other, begin=self.contacts.begin, separate=self.contacts.separate)

    def _batch_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """Rows of our bodies in pymunk's batch order (stable while no body is added)."""
        ids = pb.Buffer()
        pb.get_space_bodies(self.space, pb.BodyFields.BODY_ID, ids)
        order = {body_id: row for row, body_id in enumerate(memoryview(ids.int_buf()).cast("P"))}
        return (
            np.array([order[b.id] for b in self._bodies], dtype=np.intp),
            np.array([order[c.id] for c in self._controls], dtype=np.intp),
        )

    # ------------------------------------------------------------- interface
    @property
    def time_s(self) -> float:
        """Simulated time, an exact multiple of the physics step [s]."""
        return self.steps * self.step_s

    @property
    def n_robots(self) -> int:
        return len(self.ids)

    def index(self, robot_id: int) -> int:
        try:
            return self._index_of[robot_id]
        except KeyError:
            raise KeyError(f"no robot with id {robot_id} in the twin") from None

    def nudge(self, robot_id: int, dx_m: float, dy_m: float) -> None:
        """Move a robot by hand, this far across the table (a person nudging it, a test): the
        body is put there, at rest, and the physics goes on from there."""
        body = self._bodies[self.index(robot_id)]
        x, y = body.position
        self._put_down(body, x + dx_m, y + dy_m, body.angle)

    def place(self, robot_id: int, x_m: float, y_m: float, heading_rad: float) -> None:
        """Put a robot down at rest at a pose, its wheels and their setpoints at zero (a new
        episode on its part of the table)."""
        i = self.index(robot_id)
        self._put_down(self._bodies[i], x_m, y_m, heading_rad)
        self.wheel_rpm[i] = 0.0
        self.wheel_target_rpm[i] = 0.0

    def _put_down(self, body: pymunk.Body, x_m: float, y_m: float, heading_rad: float) -> None:
        body.position = (x_m, y_m)
        body.angle = heading_rad
        body.velocity = (0.0, 0.0)
        body.angular_velocity = 0.0
        self.space.reindex_shapes_for_body(body)
        self._state_read = None

    def replace_obstacle(self, index: int, obstacle: Obstacle) -> None:
        """Put another obstacle where obstacle ``index`` of the scenario was."""
        scenario = self.config.scenario
        obstacles = [*scenario.obstacles]
        obstacles[index] = obstacle
        self.config = self.config.model_copy(
            update={"scenario": scenario.model_copy(update={"obstacles": obstacles})}
        )
        for shape in self._obstacle_shapes[index]:
            self.space.remove(shape)
            self.contacts.forget(shape)
        self._obstacle_shapes[index] = self._add_obstacle(index, obstacle)

    def command_wheels(self, robot_id: int, left_rpm: float, right_rpm: float) -> None:
        """A wheel command reached robot ``robot_id``: new setpoint, watchdog fed, as
        :meth:`command_fleet` sets them (in plain floats: the radio delivers a frame at a
        time, and arrays of one cost this three times as much)."""
        i = self.index(robot_id)
        limit, dead = self.drive.max_wheel_rpm, self.config.robot.motor_dead_band_rpm
        scale = self.motor_scale[i]
        gain_left, gain_right = self.build.motor_gain[i]
        self.wheel_target_rpm[i] = (
            0.0 if abs(left_rpm) < dead else scale * gain_left * min(max(left_rpm, -limit), limit),
            0.0 if abs(right_rpm) < dead else scale * gain_right * min(max(right_rpm, -limit), limit),
        )
        self.last_command_s[i] = self.time_s
        self._watchdog_due_s = float(self.last_command_s.min()) + self.config.robot.firmware_watchdog_s

    def command_fleet(self, left_rpm: np.ndarray, right_rpm: np.ndarray) -> None:
        """Wheel commands reached every robot at once ((N,) each, in the order of :attr:`ids`):
        new setpoints, watchdogs fed.

        The on-board loop cannot exceed the motor limit, so each setpoint is clipped to it
        wheel by wheel, as the firmware does; a setpoint inside the motor's dead band does
        not turn the wheel.
        """
        wheel_setpoints(
            np.ascontiguousarray(left_rpm, dtype=np.float64),
            np.ascontiguousarray(right_rpm, dtype=np.float64),
            float(self.drive.max_wheel_rpm),
            float(self.config.robot.motor_dead_band_rpm),
            self.motor_scale,
            self._motor_gain,
            self.wheel_target_rpm,
        )
        self.last_command_s[:] = self.time_s
        self._watchdog_due_s = float(self.last_command_s.min()) + self.config.robot.firmware_watchdog_s

    def sag_batteries(self, sag: dict[int, float]) -> None:
        """Robot id -> fraction of its motors' voltage lost to a sagging battery: its wheels
        reach that much less of each setpoint, and its battery reads that much of its range
        lower."""
        for robot_id, fraction in sag.items():
            i = self.index(robot_id)
            self.motor_scale[i] = 1.0 - fraction
            self.battery.sag[i] = fraction

    def state(self) -> np.ndarray:
        """(N, 6): every robot's x, y, heading (wrapped to (-pi, pi]), vx, vy, angular rate,
        in one read a physics step (poses and velocities, asked for one after the other,
        share it). The twin's own array until the next step: read it, do not change it."""
        if self._state_read is None:
            buffer = self._state_buffer
            buffer.clear()
            pb.get_space_bodies(self.space, _STATE, buffer)
            table = np.frombuffer(buffer.float_buf(), dtype=np.float64).reshape(-1, _STATE_STRIDE)
            self._state_read = np.empty((self.n_robots, 6))
            read_state(table, self._robot_rows, _STATE_COLUMNS, self._state_read)
        return self._state_read

    def poses(self) -> np.ndarray:
        """Ground-truth poses, (N, 3) of x [m], y [m], heading [rad] wrapped to (-pi, pi]."""
        return self.state()[:, :3].copy()

    def velocities(self) -> np.ndarray:
        """Ground-truth velocities, (N, 3) of vx, vy [m/s] and angular rate [rad/s]."""
        return self.state()[:, 3:].copy()

    def step(self, n: int = 1) -> None:
        """Advance the physics by ``n`` fixed steps."""
        if self.n_robots == 0:
            for _ in range(n):
                self.space.step(self.step_s)
            self.steps += n
            return
        wheels, targets, lag = self.wheel_rpm, self.wheel_target_rpm, self._lag_alpha
        to_vwh, ratio = self._wheels_to_vwh, self._radius_ratio
        rows, controls = self._robot_rows, self._control_rows
        buffer, space, step_s = self._buffer, self.space, self.step_s
        self._state_read = None
        for _ in range(n):
            if self.steps * step_s >= self._watchdog_due_s:
                self._fire_watchdog()
            buffer.clear()
            pb.get_space_bodies(space, _FIELDS, buffer)
            table = np.frombuffer(buffer.float_buf(), dtype=np.float64).reshape(-1, _STRIDE)
            drive_control_bodies(table, rows, controls, wheels, targets, lag, to_vwh, ratio, _ANGLE, _VEL)
            pb.set_space_bodies(space, _FIELDS, buffer)
            space.step(step_s)
            self.steps += 1
        # The battery integrates the wheels' load in slices of about 0.1 s: plenty for
        # a discharge that takes an hour, and cheap when the radio splits every frame
        # of steps into several calls.
        self._undrained_s += n * self.step_s
        if self._undrained_s >= BATTERY_SLICE_S:
            self.battery.drain(np.abs(wheels) / self.drive.max_wheel_rpm, self._undrained_s)
            self._undrained_s = 0.0

    def _fire_watchdog(self) -> None:
        timeout = self.config.robot.firmware_watchdog_s
        stale = self.time_s - self.last_command_s >= timeout
        self.watchdog_stops += int(np.count_nonzero(stale & (self.wheel_target_rpm != 0.0).any(axis=1)))
        self.wheel_target_rpm[stale] = 0.0
        # Stopped robots re-arm only with their next command.
        self.last_command_s[stale] = math.inf
        remaining = self.last_command_s[np.isfinite(self.last_command_s)]
        self._watchdog_due_s = float(np.min(remaining)) + timeout if remaining.size else math.inf
