"""From a browser's validated message to its handler, in its lane, and back as a future.

The command table (:mod:`arena.console.command_table`) says which handler runs a message
and whether it is urgent; this puts it in that lane (:mod:`arena.console.lanes`) and knows
no command by name. The future holds the reply's result (a dict) or the refusal; a handler
that answers with a future (a plan, a reset) is answered once that one is done, while the
loop goes on ticking.
"""

from __future__ import annotations

from concurrent.futures import Future
from typing import Any

from arena.console.command_table import COMMANDS, CommandContext
from arena.console.lanes import QUEUE_LIMIT, CommandLanes
from arena.console.robot_commands import forward, refused
from stack.runtime.call_queue import QueueFull


class Dispatcher:
    def __init__(self, context: CommandContext, lanes: CommandLanes) -> None:
        self.context, self.lanes = context, lanes

    def submit(self, message: Any) -> Future:
        """Queue ``message`` for the loop's thread (from any thread)."""
        command = COMMANDS[message.type]
        context = self.context
        if command.urgent:
            return self.lanes.once(
                (message.type, getattr(message, "robot", None)), lambda: command.run(context, message)
            )
        try:
            queued = self.lanes.queued.put(lambda: command.run(context, message))
        except QueueFull:
            return refused(
                f"busy: {QUEUE_LIMIT} commands are waiting for the loop; this one was not queued"
                " (stops always are)"
            )
        reply: Future = Future()

        def answered(queued: Future) -> None:
            error = queued.exception()
            if error is not None:
                reply.set_exception(error)
            elif isinstance(queued.result(), Future):
                forward(queued.result(), reply)
            else:
                reply.set_result(queued.result())

        queued.add_done_callback(answered)
        return reply
