"""The scene: the table, its markers, the overhead camera, and a scenario's robots and
obstacles (both backends read them).

Every value is in SI units unless its name says otherwise (``*_deg``, ``*_px``). The world
frame has its origin at the table's lower-left corner, x along the long side, y along the
short side, headings counter-clockwise from +x.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field, model_validator

from stack.config.base import ConfigModel, Point, Positive


class TableConfig(ConfigModel):
    width_m: Annotated[float, Field(gt=0, le=10)] = 1.20
    """Table extent along x [m]."""
    height_m: Annotated[float, Field(gt=0, le=10)] = 0.80
    """Table extent along y [m]."""
    wall_thickness_m: Positive = 0.02
    """Thickness of the twin's border walls, outside the table [m]."""


class MarkerLayout(ConfigModel):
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


class CameraConfig(ConfigModel):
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


class CircleObstacle(ConfigModel):
    kind: Literal["circle"]
    center_m: Point
    """[m]"""
    radius_m: Positive
    """[m]"""


class RectObstacle(ConfigModel):
    kind: Literal["rect"]
    center_m: Point
    """[m]"""
    size_m: tuple[Positive, Positive]
    """Extent along its own x and y [m]."""
    angle_deg: float = 0.0
    """Rotation counter-clockwise from the table's x axis [deg]."""


class PolygonObstacle(ConfigModel):
    kind: Literal["polygon"]
    points_m: Annotated[list[Point], Field(min_length=3)]
    """Outline in order, convex or concave, not self-intersecting [m]."""


Obstacle = Annotated[CircleObstacle | RectObstacle | PolygonObstacle, Field(discriminator="kind")]


class RobotPlacement(ConfigModel):
    """One robot of a scenario: its id (= its marker id), start pose and goal."""

    id: Annotated[int, Field(ge=0, le=1023)]
    """The robot's id and its marker's id in the dictionary."""
    start_xy_m: Point
    """Where the robot starts (the twin puts it there; the table's robot is found there) [m]."""
    start_heading_deg: float = 0.0
    """Its heading at the start, counter-clockwise from +x [deg]."""
    goal_xy_m: Point | None = None
    """Where it is sent; not set: it has no goal and stays [m]."""


class AntipodalSwap(ConfigModel):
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


class Scenario(ConfigModel):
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
