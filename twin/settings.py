"""The twin's own settings, ``[backend.twin]``: its physics, its synthetic camera's
effects and look, and the faults a soak injects.

The twin's backend names :class:`TwinSettings` in its registry line (``run/backends.py``), so
the config checks ``[backend.twin]`` against it without importing the twin: this module
imports nothing of the twin, nor pymunk. The twin reads its settings with
:func:`twin_settings`.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING, Annotated, Any

from pydantic import Field

from stack.config.base import ConfigModel, NonNegative, PluginSettings, Positive, Probability, Span, at_most

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig

NAME = "twin"
"""The twin's name in the backend registry, and so its table: ``[backend.twin]``."""


class CameraEffects(ConfigModel):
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


class SceneLook(ConfigModel):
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


class RobotBuild(ConfigModel):
    """How the twin builds its robots (``[backend.twin.robot]``): what its physics needs of a
    body beyond the fleet's geometry, and how unequal it draws the fleet's wheels and motors
    (a robot that ``robot.units`` describes is built as described)."""

    mass_kg: Positive = 0.12
    """A robot's mass [kg]."""
    traction_force_n: Positive = 1.0
    """Largest force the wheels can push with before slipping [N]."""
    wheel_radius_spread: Annotated[float, Field(ge=0, le=0.2)] = 0.0
    """Relative standard deviation of a wheel's radius across the fleet (wheels cut and tyres
    worn unequally); each wheel's is drawn from the run's seed."""
    motor_gain_spread: Annotated[float, Field(ge=0, le=0.5)] = 0.0
    """Relative standard deviation of a motor's gain across the fleet (motors and their speed
    loops differ); drawn per wheel from the run's seed."""


class PhysicsConfig(ConfigModel):
    step_s: Annotated[float, Field(ge=1e-5, le=0.1)] = 1.0 / 240.0
    """Fixed physics step [s]; camera, radio and control events fall on step boundaries."""
    iterations: Annotated[int, Field(gt=0, le=1000)] = 10
    """Constraint solver iterations per step."""
    collision_slop_m: Positive = 1e-3
    """Overlap pymunk allows before pushing shapes apart [m]."""
    env_substeps: Annotated[int, Field(ge=1, le=1000)] = 4
    """Physics steps per step of the gymnasium and PettingZoo environments."""


class FaultConfig(ConfigModel):
    """The twin: faults injected into a run (``arena soak``), drawn anew for every seed; all
    off by default. Windows (stalls, occlusions, latency spikes) come as a Poisson process
    at the given rate, each lasting a duration drawn from its span."""

    frame_drop_prob: Annotated[Span, at_most(1.0)] = (0.0, 0.0)
    """Probability that a frame is dropped, drawn per episode (on top of ``effects.drop_prob``)."""
    stalls_per_min: Annotated[float, Field(ge=0, le=60)] = 0.0
    """The camera delivers nothing for a while (a USB hiccup, a busy host)."""
    stall_s: Span = (0.2, 0.8)
    """How long a stall lasts [s]."""
    occlusions_per_min: Annotated[float, Field(ge=0, le=60)] = 0.0
    """Per robot: its marker is hidden (a hand, a cable, glare)."""
    occlusion_s: Span = (0.2, 1.5)
    """How long an occlusion lasts [s]."""
    radio_loss_prob: Annotated[Span, at_most(0.5)] = (0.0, 0.0)
    """Probability that a radio frame is lost, drawn per episode (instead of ``radio.loss_prob``
    when the high end is above 0)."""
    latency_spikes_per_min: Annotated[float, Field(ge=0, le=60)] = 0.0
    """Radio frames are late for a while (a busy channel, retries)."""
    latency_spike_s: Span = (0.1, 0.5)
    """How long a latency spike lasts [s]."""
    latency_spike_extra_s: Span = (0.05, 0.3)
    """Delay added to every frame sent during a spike [s]."""
    wheel_slip: Annotated[Span, at_most(0.9)] = (0.0, 0.0)
    """Fraction of the wheels' speed lost to slip, drawn per episode (instead of
    ``robot.wheel_slip`` when the high end is above 0)."""
    battery_sag: Annotated[Span, at_most(0.9)] = (0.0, 0.0)
    """Per robot: fraction of the motors' voltage lost to a sagging battery (the wheels turn
    that much slower, the battery reads that much of its range lower), drawn per episode."""


class TwinSettings(PluginSettings):
    """The twin's own settings (the table ``[backend.twin]``)."""

    physics: PhysicsConfig = PhysicsConfig()
    robot: RobotBuild = RobotBuild()
    effects: CameraEffects = CameraEffects()
    look: SceneLook = SceneLook()
    faults: FaultConfig = FaultConfig()

    def cross_checks(self, config: ArenaConfig) -> Iterator[tuple[str, str]]:
        """Checks against the rest of the config, each ``(dotted key, message)``: the loop's
        period is at least one physics step."""
        period, step = config.timing.control_period_s, self.physics.step_s
        if period is not None and period < step:
            yield "timing.control_period_s", f"expected at least the physics step {step:.6f} s, got {period}"


def twin_settings(config: ArenaConfig) -> TwinSettings:
    """The twin's settings in ``config`` (its ``[backend.twin]`` table over the defaults)."""
    return config.backend.settings(TwinSettings, NAME)


def with_twin(config: ArenaConfig, **tables: Any) -> ArenaConfig:
    """``config`` with tables of ``[backend.twin]`` replaced (``effects=CameraEffects(...)``),
    or updated key by key where given as a dict (``effects={"noise_std": 4.0}``)."""
    twin = twin_settings(config)
    update = {
        name: getattr(twin, name).model_copy(update=value) if isinstance(value, dict) else value
        for name, value in tables.items()
    }
    backend = config.backend.model_copy(update={NAME: twin.model_copy(update=update)})
    return config.model_copy(update={"backend": backend})
