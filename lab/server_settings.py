"""What a lab server runs its jobs with, written to its state folder when it starts so that
each job's process (:mod:`lab.job`) reads the same."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

from stack.runtime.backend import BackendOptions

FILE = "server.json"


@dataclass(frozen=True)
class ServerSettings:
    backend: str = "twin"
    devices: dict[str, str] = field(default_factory=dict)
    """The backend's own arguments (:attr:`BackendOptions.devices`): the table's serial port
    and camera."""
    profile: str | None = None
    safety: str = "barriers"
    job_limit_s: float = 1800.0
    """Wall time a job may take, check and run together [s]: past it the job is stopped."""

    def backend_options(self) -> BackendOptions:
        return BackendOptions(devices=self.devices)

    def save(self, state: Path) -> None:
        (state / FILE).write_text(json.dumps(asdict(self), indent=2))

    @classmethod
    def load(cls, state: Path) -> ServerSettings:
        return cls(**json.loads((state / FILE).read_text()))
