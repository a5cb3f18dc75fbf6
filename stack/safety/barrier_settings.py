"""``[safety.barriers]``: the barrier filter's settings (:mod:`stack.safety.barriers`), and
the deadlock breaker's it shares (:mod:`stack.safety.deadlocks`)."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from stack.config.schema import PluginSettings


class BarrierSettings(PluginSettings):
    offset_m: Annotated[float, Field(gt=0, le=0.1)] = 0.01
    """The point steered, this far ahead of the axle [m]: shorter keeps the robots' distance
    tighter, longer turns them more eagerly."""
    gap_m: Annotated[float, Field(ge=0, le=0.5)] = 0.006
    """Space kept between two robots' circumscribed circles, and between a robot's and an
    obstacle [m]."""
    gamma: Annotated[float, Field(gt=0, le=1000)] = 4.0
    """How fast a barrier may be approached: its value may fall at most gamma times itself per
    second [1/s]."""
    reach_m: Annotated[float, Field(gt=0, le=5)] = 0.3
    """Robots and obstacles farther than this are not looked at [m]."""
    delay_s: Annotated[float, Field(ge=0, le=2)] | None = None
    """From a pose's exposure to the wheels' response [s]; unset: the config's timing (the
    pose's latency, the radio's, a camera frame) and the motors' time constant."""
    route_clearance_m: Annotated[float, Field(ge=0, le=0.05)] = 0.006
    """Clearance the routes keep from the obstacles beyond the guard band, under this filter
    [m]: a route along the guard band's edge runs inside the obstacles' barrier (the gap's
    half, the margin for the delay), which holds a robot there for good. Half the gap, a
    cell of the map and the delay's margin at route speeds."""
    deadlock_after_s: Annotated[float, Field(gt=0)] = 3.0
    """No progress for this long, though the controller asks to move: a deadlock [s]."""
    deadlock_progress_m: Annotated[float, Field(gt=0, le=0.5)] = 0.01
    """Progress is the steered point getting this far from where it was, not back against its
    wish [m]: two robots that jostle to and fro in each other's way make none, nor does a
    robot pushed back by another."""
    deadlock_circle_s: Annotated[float, Field(gt=0)] = 4.0
    """How long a deadlocked crowd circles before its controllers drive again [s]. 8 s swaps
    sixteen robots 20-22 % faster, but left a robot out of time in 3 of 300 soaked episodes,
    where 4 s did in 1 (docs/benchmarks.md)."""
    deadlock_speed_m_s: Annotated[float, Field(gt=0, le=1)] = 0.02
    """How fast the outermost robot of a circling crowd goes [m/s]: slowly, since a crowd
    circling fast in a jam leaves the conditions' first-order view of it behind."""
    give_way_m: Annotated[float, Field(ge=0, le=0.1)] = 0.01
    """How far a robot standing at its goal steps aside, at ``deadlock_speed_m_s``, for a
    stuck robot beside it, away from it [m]: about a goal's tolerance, so that it stays at
    its goal (0: never; the crowd circles at once)."""
    half_turn_after: Annotated[int, Field(ge=0)] = 2
    """A pair of robots deadlocked together for the this-many-th time running (each within
    ``deadlock_memory_s`` of the last) turns half round (0: never):
    each to where the other was, where two robots meeting head on want to go, if the map
    leaves room for the turn. A pair turned a quarter (``deadlock_circle_s``) drove back
    into its jam, again and again for minutes, where one robot stood on the other's goal
    and the other wanted to go past it: two of 500 soak episodes of the swap ran out of
    time so. Larger crowds keep to the quarter: their half turns, and turns against the
    table's edge, left robots pinned outside the ring of robots home."""
    deadlock_memory_s: Annotated[float, Field(gt=0)] = 20.0
    """Deadlocks of a robot this close after each other count as running [s]."""
    bent_speed_m_s: Annotated[float, Field(gt=0, le=1)] = 0.06
    """A bent command moves a robot's steered point no faster than the controller's wish, or
    than this where the wish is slower [m/s]. The nearest safe command can lie far out on an
    edge of the safe set: a robot asked to creep, pushed back and forth by a crowd, was sent
    at 0.18 m/s, and its motors' lag then carried it past its margin for the delay."""
