"""What a browser may send the console, validated before anything acts on it.

Every message is a JSON object with a ``type`` and, optionally, an ``id`` that
the reply repeats. Numbers are checked for type, finiteness and range here;
whether a command fits a robot's state is the command surface's to say. Which
model validates which ``type``, and what runs it, is the command table's
(:mod:`arena.console.command_table`).
"""

from __future__ import annotations

import json
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError

Metres = Annotated[float, Field(ge=-10.0, le=10.0, allow_inf_nan=False)]
Point = tuple[Metres, Metres]
RobotId = Annotated[int, Field(strict=True, ge=0, le=1023)]
"""A whole JSON number: "1", true and 1.0 are not robot ids (the scenario's ids are checked
by the command surface)."""


class _Message(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    id: Annotated[int, Field(ge=0)] | None = None
    """Echoed in the reply, so a page can match replies to what it sent."""


class Plan(_Message):
    type: Literal["plan"]
    robot: RobotId
    goal: Point
    start: Point | None = None
    """Default: where the robot stands."""
    planner: str | None = None
    nodes: Annotated[int, Field(ge=2, le=20000)] | None = None
    epsilon_m: Annotated[float, Field(gt=0.0, le=1.5, allow_inf_nan=False)] | None = None
    radius_m: Annotated[float, Field(gt=0.0, le=1.5, allow_inf_nan=False)] | None = None
    time_limit_s: Annotated[float, Field(gt=0.0, le=10.0, allow_inf_nan=False)] | None = None


class PlanAll(_Message):
    type: Literal["plan_all"]


class RobotCommand(_Message):
    type: Literal["start", "override", "battery", "cancel_plan"]
    robot: RobotId


class StopRobot(_Message):
    type: Literal["stop"]
    robot: RobotId


class StartAll(_Message):
    type: Literal["start_all"]


class StopAll(_Message):
    type: Literal["stop_all"]


class Drive(_Message):
    type: Literal["drive"]
    robot: RobotId
    v_m_s: Annotated[float, Field(ge=-1.0, le=1.0, allow_inf_nan=False)]
    w_rad_s: Annotated[float, Field(ge=-20.0, le=20.0, allow_inf_nan=False)]


class Pause(_Message):
    """Pause and resume (the twin's: refused where the clock is the wall's)."""

    type: Literal["pause", "resume"]


class Switch(_Message):
    """A fresh mission on the same scenario."""

    type: Literal["reset"]


class Survey(_Message):
    """The table surveyed again."""

    type: Literal["survey"]


class Reconnect(_Message):
    """Open the devices again after one was lost."""

    type: Literal["reconnect"]


SLOWEST, FASTEST = 0.05, 1000.0
"""The twin's speed factor: a twentieth of real time (a second of the twin in 20 s) up to a
thousand times it ("max" runs as fast as the loop can). Slower would leave the loop asleep for
minutes between ticks (1e-6 froze it; 1e-300 overflowed its pacing)."""


class Speed(_Message):
    type: Literal["speed"]
    speed: Annotated[float, Field(ge=SLOWEST, le=FASTEST, allow_inf_nan=False)] | Literal["max"]


class Scenario(_Message):
    type: Literal["scenario"]
    name: Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_-]+$")]


class AddBox(_Message):
    type: Literal["add_box"]
    center_m: Point
    size_m: tuple[
        Annotated[float, Field(ge=0.005, le=0.5, allow_inf_nan=False)],
        Annotated[float, Field(ge=0.005, le=0.5, allow_inf_nan=False)],
    ]
    angle_deg: Annotated[float, Field(ge=-360.0, le=360.0, allow_inf_nan=False)] = 0.0


MAX_MESSAGE_BYTES = 4096
"""Longer messages are refused unread (nothing a console sends is this long)."""


class BadMessage(ValueError):
    """A message that is not valid JSON, of no known type, or with a bad field; says which."""

    def __init__(self, reason: str, message_id: int | None = None) -> None:
        super().__init__(reason)
        self.message_id = message_id
        """The refused message's ``id`` where it had a whole number there, for the reply."""


def _id_of(text: str | bytes) -> int | None:
    try:
        value = json.loads(text).get("id")
    except (ValueError, AttributeError):
        return None
    return value if type(value) is int and value >= 0 else None


def validate(text: str | bytes, adapter: TypeAdapter[Any]) -> Any:
    """The message ``adapter`` validates (the command table's), or :class:`BadMessage` naming
    what is wrong."""
    if len(text) > MAX_MESSAGE_BYTES:
        raise BadMessage(f"message of {len(text)} bytes, at most {MAX_MESSAGE_BYTES}")
    try:
        return adapter.validate_json(text)
    except ValidationError as exc:
        error = exc.errors()[0]
        where = ".".join(str(p) for p in error["loc"]) or "message"
        raise BadMessage(f"{where}: {error['msg']}", _id_of(text)) from None
