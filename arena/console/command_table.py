"""The console's commands in one table: each message type a page may send, the typed message
that validates it (:mod:`arena.console.messages`), whether it is urgent, and what runs it.

A new command is its message model, one :class:`ConsoleCommand` in :data:`COMMANDS` and its
handler. The session (:mod:`arena.console.session`) runs a command's handler on the loop's
thread, between two ticks, and knows no command by name: an urgent one (a stop) goes ahead of
every queue and is not counted against a browser's budget, the rest wait their turn. Whether
a command fits a robot's state is the command surface's to say (its refusal is the reply).
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated, Any, Protocol, Union, cast, get_args

from pydantic import BaseModel, Field, TypeAdapter

from arena.console import messages
from arena.console.robot_commands import robot_command, stop

if TYPE_CHECKING:
    from arena.console.twin_controls import TwinControls
    from stack.planning.search import SearchProgress
    from stack.runtime.backend import Backend
    from stack.runtime.mission import Mission

Reply = dict[str, Any] | Future
"""A handler's reply: at once, or a future answered once the work is done (a plan, a reset)."""


class CommandContext(Protocol):
    """What a handler sees of the console's session."""

    mission: Mission | None
    backend: Backend | None
    twin: TwinControls

    def need_mission(self) -> Mission:
        """The running mission, or a refusal saying why there is none."""
        ...

    def switch(self, message: Any) -> Future:
        """Reset, another scenario, or the devices opened again."""
        ...

    def survey(self) -> dict[str, Any]:
        """The table surveyed again."""
        ...

    def on_progress(self, robot_id: int, progress: SearchProgress) -> None:
        """A plan's tree as it grows, for the pages."""
        ...


@dataclass(frozen=True)
class ConsoleCommand:
    message: type[BaseModel]
    """The model that validates it (its ``type`` names it, and the commands it shares it with)."""
    run: Callable[[CommandContext, Any], Reply]
    urgent: bool = False
    """Ahead of every queue, and one pending per robot however often it is asked (a stop)."""


def _stop(context: CommandContext, message: Any) -> Reply:
    if context.mission is None:
        return {"stopped": "no mission is running: its robots were stopped as it ended"}
    return stop(message, context.mission)


def _robot(context: CommandContext, message: Any) -> Reply:
    return robot_command(message, context.need_mission(), context.on_progress)


def _twin(context: CommandContext, message: Any) -> Reply:
    return context.twin.handle(message, context.mission, context.backend)


def _commands(*entries: ConsoleCommand) -> dict[str, ConsoleCommand]:
    """Each entry under every ``type`` its message takes; a type is taken once."""
    table: dict[str, ConsoleCommand] = {}
    for entry in entries:
        for kind in get_args(entry.message.model_fields["type"].annotation):
            if kind in table:
                raise ValueError(f"console command {kind!r} is in the table twice")
            table[kind] = entry
    return table


COMMANDS: dict[str, ConsoleCommand] = _commands(
    ConsoleCommand(messages.StopAll, _stop, urgent=True),
    ConsoleCommand(messages.StopRobot, _stop, urgent=True),
    ConsoleCommand(messages.RobotCommand, _robot),
    ConsoleCommand(messages.Plan, _robot),
    ConsoleCommand(messages.PlanAll, _robot),
    ConsoleCommand(messages.StartAll, _robot),
    ConsoleCommand(messages.Drive, _robot),
    ConsoleCommand(messages.Pause, _twin),
    ConsoleCommand(messages.Speed, _twin),
    ConsoleCommand(messages.AddBox, _twin),
    ConsoleCommand(messages.Switch, lambda context, message: context.switch(message)),
    ConsoleCommand(messages.Scenario, lambda context, message: context.switch(message)),
    ConsoleCommand(messages.Reconnect, lambda context, message: context.switch(message)),
    ConsoleCommand(messages.Survey, lambda context, message: context.survey()),
)

_MODELS: Any = Union[tuple(dict.fromkeys(entry.message for entry in COMMANDS.values()))]  # noqa: UP007
"""Every model of the table, once each (a union built at run time)."""
_ADAPTER: TypeAdapter[Any] = TypeAdapter(cast("Any", Annotated[_MODELS, Field(discriminator="type")]))


def parse(text: str | bytes) -> Any:
    """The validated message of any command of the table, or a
    :class:`~arena.console.messages.BadMessage` naming what is wrong."""
    return messages.validate(text, _ADAPTER)


def is_urgent(kind: str) -> bool:
    return COMMANDS[kind].urgent
