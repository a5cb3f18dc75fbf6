"""The operator's commands to the robots, from a page's message to the command surface.

Plan one robot (the page's planner settings over the config's) or all, start,
stop, override, drive by hand, ask a battery, cancel a plan, stop all. Each
runs on the loop's thread; a plan's reply is a future, answered once its
route is installed while the loop goes on. Refusals are the command surface's
(:class:`~stack.runtime.fleet.CommandRefused`, with the reason).
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future
from typing import TYPE_CHECKING, Any

from stack.runtime.fleet import CommandRefused

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig, PlannerConfig
    from stack.planning.search import SearchProgress
    from stack.runtime.mission import Mission

Watch = Callable[[int, "SearchProgress"], None]


def forward(source: Future, target: Future, reply: Callable[[Any], Any] = lambda result: result) -> None:
    """Once ``source`` ends, ``target`` gets ``reply(result)``, or the exception."""

    def done(finished: Future) -> None:
        error = finished.exception()
        if error is not None:
            target.set_exception(error)
        else:
            target.set_result(reply(finished.result()))

    source.add_done_callback(done)


def then(future: Future, reply: Callable[[Any], dict[str, Any]]) -> Future:
    """A future of ``reply(result)`` once ``future`` has its result (or its refusal)."""
    replied: Future = Future()
    forward(future, replied, reply)
    return replied


def refused(reason: str) -> Future:
    """A future that is a refusal already."""
    future: Future = Future()
    future.set_exception(CommandRefused(reason))
    return future


def stop(message: Any, mission: Mission) -> dict[str, Any]:
    """STOP ALL or one robot's stop; the reply says at which of the loop's ticks it was sent."""
    if message.type == "stop_all":
        mission.commands.stop_all()
    else:
        mission.commands.stop(message.robot)
    return {"iteration": mission.view().iteration}


def robot_command(message: Any, mission: Mission, watch: Watch) -> dict[str, Any] | Future:
    """Run one of the operator's commands; ``watch(robot, progress)`` sees a plan's tree grow."""
    kind = message.type
    commands = mission.commands
    if kind == "plan":
        robot = message.robot
        planned = commands.plan_later(
            robot,
            message.goal,
            start_m=message.start,
            params=planner_params(mission.config, message),
            progress=lambda progress: watch(robot, progress),
        )
        return then(
            planned,
            lambda result: {
                "solved": result.solved,
                "cost_m": round(result.cost, 4),
                "time_s": round(result.time_s, 4),
                "goal_distance_m": round(result.goal_distance_m, 4),
                "iterations": result.iterations,
                "nodes": result.nodes,
            },
        )
    if kind == "plan_all":
        return then(
            commands.plan_all_later(),
            lambda plan: {
                "planned": sorted(plan.results),
                "failed": {str(k): v for k, v in plan.errors.items()},
                "crossings": [c.as_json() for c in plan.crossings],
            },
        )
    if kind == "start_all":
        return {"started": commands.start_all()}
    if kind == "drive":
        commands.drive(message.robot, message.v_m_s, message.w_rad_s)
        return {}
    getattr(commands, kind)(message.robot)  # start, override, battery, cancel_plan
    return {}


def planner_params(config: ArenaConfig, message: Any) -> PlannerConfig:
    """The config's planner settings with the page's over them, validated as the config is."""
    from stack.planning.registry import planner_params as with_values

    wanted = {
        "planner": message.planner,
        "nodes": message.nodes,
        "epsilon_m": message.epsilon_m,
        "radius_m": message.radius_m,
        "time_limit_s": message.time_limit_s,
    }
    try:
        return with_values(config.planner, **{k: v for k, v in wanted.items() if v is not None})
    except ValueError as exc:
        raise CommandRefused(f"planner settings: {exc.errors()[0]['msg']}") from None  # type: ignore[attr-defined]
