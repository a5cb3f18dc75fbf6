"""Typed configuration tree of the arena: the whole tree, assembled from its parts' tables.

Every value is in SI units unless its name says otherwise (``*_deg``, ``*_px``, ``*_rpm``).
The world frame has its origin at the table's lower-left corner, x along the long side, y
along the short side, headings counter-clockwise from +x.

The stack's own tables are defined beside this module (:mod:`~stack.config.scene`,
:mod:`~stack.config.fleet`, :mod:`~stack.config.parts`). The plug-ins' and the backends'
settings are theirs: each is declared beside its code and registered with its registry
entry, and the config finds the registries through :mod:`stack.config.plugin_points`, so
that the schema imports no part. The models only check types and single-value ranges;
checks that need more than one value (an obstacle off the table, a robot id used twice) or
a registry (a planner's name, a plug-in's table) live in :mod:`stack.config.checks`, so
that every error can name its file and key.
"""

from __future__ import annotations

from stack.config.base import (
    ConfigModel,
    NonNegative,
    PluginSettings,
    PluginTable,
    Point,
    Positive,
    Probability,
    Span,
)
from stack.config.fleet import BatteryConfig, RadioConfig, RobotConfig, RobotUnit
from stack.config.parts import (
    BackendTables,
    ControlConfig,
    PerceptionConfig,
    PlannerConfig,
    SafetyConfig,
    TimingConfig,
)
from stack.config.scene import (
    AntipodalSwap,
    CameraConfig,
    CircleObstacle,
    MarkerLayout,
    Obstacle,
    PolygonObstacle,
    RectObstacle,
    RobotPlacement,
    Scenario,
    TableConfig,
)

__all__ = [
    "AntipodalSwap",
    "ArenaConfig",
    "BackendTables",
    "BatteryConfig",
    "CameraConfig",
    "CircleObstacle",
    "ConfigModel",
    "ControlConfig",
    "MarkerLayout",
    "NonNegative",
    "Obstacle",
    "PerceptionConfig",
    "PlannerConfig",
    "PluginSettings",
    "PluginTable",
    "Point",
    "PolygonObstacle",
    "Positive",
    "Probability",
    "RadioConfig",
    "RectObstacle",
    "RobotConfig",
    "RobotPlacement",
    "RobotUnit",
    "SafetyConfig",
    "Scenario",
    "Span",
    "TableConfig",
    "TimingConfig",
]


class ArenaConfig(ConfigModel):
    """The whole tree: one file (with its includes) loads into one of these."""

    table: TableConfig = TableConfig()
    markers: MarkerLayout = MarkerLayout()
    camera: CameraConfig = CameraConfig()
    robot: RobotConfig = RobotConfig()
    radio: RadioConfig = RadioConfig()
    perception: PerceptionConfig = PerceptionConfig()
    planner: PlannerConfig = PlannerConfig()
    control: ControlConfig = ControlConfig()
    safety: SafetyConfig = SafetyConfig()
    timing: TimingConfig = TimingConfig()
    backend: BackendTables = BackendTables()
    scenario: Scenario = Scenario()
