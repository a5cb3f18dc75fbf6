"""One job of the lab's queue as the queue keeps it and the API gives it, and a queued job's
forecast (:mod:`lab.forecast` makes them; :mod:`lab.queue` keeps the jobs)."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from typing import Any

START_S = 15.0
"""What a job takes besides its run, in an estimate (its processes' start, the survey,
the results written) [s]."""


@dataclass(frozen=True)
class Forecast:
    position: int
    """The jobs that go before it on the tables that may take it, active ones included (0:
    it is next)."""
    eta_s: float | None
    """How long until it should start [s]; None when no table serves it."""
    waiting_for: str | None = None
    """Why it has no estimate: no table it may run on takes from this queue."""


@dataclass(frozen=True)
class Job:
    id: str
    user: str
    program: str
    """The program's file name as submitted."""
    scenario: str
    """A shipped scenario's name, or an uploaded one's (its text in ``scenario_toml``)."""
    options: str
    """The job's options as JSON (episodes, duration, faults...)."""
    state: str
    reason: str
    submitted_s: float
    state_s: float
    """When it entered its state (Unix time) [s]."""
    started_s: float | None
    ended_s: float | None
    attempts: int
    cancel_asked: bool
    seq: int
    scenario_toml: str | None = None
    """An uploaded scenario's TOML text (None: ``scenario`` is a shipped one's name)."""
    priority: int = 0
    """1 for an admin's job: it goes before every other user's."""
    tag: int = 0
    """Its place in the round-robin across users (smaller goes first)."""
    table_name: str | None = None
    """The table it asked for (None: any); only a worker of that table takes it."""
    worker: str | None = None
    """The worker that has it, or had it last (None: the server's own runner, or none yet)."""
    lease: str | None = None
    """The secret of its worker's lease (None: not leased); a worker's word on the job
    counts only with it."""
    lease_until_s: float | None = None
    """When the lease lapses unless its worker is heard from (server time) [s]."""

    def as_json(self, forecast: Forecast | None = None) -> dict[str, Any]:
        """The job as the API gives it; a queued one's ``position``, ``eta_s`` and
        ``waiting_for`` from its :class:`Forecast` (null once it has left the
        queue)."""
        data = asdict(self)
        del data["scenario_toml"], data["tag"], data["lease"], data["lease_until_s"]
        data["table"] = data.pop("table_name")
        data["scenario_uploaded"] = self.scenario_toml is not None
        data["cancel_asked"] = bool(self.cancel_asked)
        data["position"] = None if forecast is None else forecast.position
        data["eta_s"] = None if forecast is None else forecast.eta_s
        data["waiting_for"] = None if forecast is None else forecast.waiting_for
        return data

    def expected_s(self, limit_s: float) -> float:
        """How long it should take, check and run [s]: its run's duration and
        :data:`START_S`, at most the server's job limit ``limit_s``."""
        try:
            duration_s = float(json.loads(self.options).get("duration_s", 60.0))
        except (ValueError, TypeError, AttributeError, OverflowError):
            duration_s = 60.0
        return min(limit_s, duration_s + START_S)
