"""Serving the console with uvicorn; a signal ends it as it ends every long job.

uvicorn catches SIGINT and SIGTERM, shuts the application down (the console's
mission ends: its robots stopped, its results written) and raises the signal
again once it is done. The console's mission is told which signal it was, so
its summary says "interrupt" or "terminate", and the process exits with the
project's statuses (130, 143).
"""

from __future__ import annotations

import signal
from types import FrameType

import uvicorn

from arena.console.app import ConsoleApp
from run.signals import EXIT_STATUS, Terminated, sigterm_raises

ENDED_BY = {signal.SIGINT: "interrupt", signal.SIGTERM: "terminate"}


class ConsoleServer(uvicorn.Server):
    def __init__(self, config: uvicorn.Config, app: ConsoleApp) -> None:
        super().__init__(config)
        self.console = app

    def handle_exit(self, sig: int, frame: FrameType | None) -> None:
        session = self.console.session
        session.ended_by = ENDED_BY.get(signal.Signals(sig), session.ended_by)
        super().handle_exit(sig, frame)


def server_config(app: ConsoleApp, host: str, port: int) -> uvicorn.Config:
    """uvicorn's settings for the console. The WebSocket protocol is wsproto's: a text frame that
    is not UTF-8 ends the connection, and the console gets close code 1007 for it (to log one
    line), where the default implementation put a traceback in the log; frames over 64 KiB are
    refused before they are read."""
    return uvicorn.Config(app, host=host, port=port, log_level="warning", ws="wsproto", ws_max_size=65536)


def serve(app: ConsoleApp, host: str, port: int) -> int:
    """Serve until the server is stopped or a signal comes; the exit status."""
    config = server_config(app, host, port)
    try:
        with sigterm_raises():
            ConsoleServer(config, app).run()
    except KeyboardInterrupt:
        return EXIT_STATUS["interrupt"]
    except Terminated:
        return EXIT_STATUS["terminate"]
    return 1 if app.session.error else 0
