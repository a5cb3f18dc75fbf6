"""The backends, by the names a run's spec, ``arena run --backend`` and the console use, and
what each says of itself before it is opened.

Each backend is declared once here (:data:`BACKEND_SPECS`): the function that opens it
(``(config, BackendOptions) -> Backend``, :mod:`stack.runtime.backend`, imported only when it
is opened), the model of its own settings (its table ``[backend.<name>]``, declared beside its
code), the command-line arguments it takes, and whether it has a ground truth. What a
backend can do once open (a simulated clock to pace, obstacles to lay) the
:class:`~stack.runtime.backend.Backend` itself says.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from stack.registry import Entry, Registry
from stack.runtime.backend import BackendOptions

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig
    from stack.runtime.backend import Backend


@dataclass(frozen=True)
class BackendArgument:
    """A command-line argument of a backend's, one of the devices it opens
    (:attr:`BackendOptions.devices`)."""

    flag: str
    option: str
    """Its name in :attr:`BackendOptions.devices`."""
    metavar: str
    help: str


@dataclass(frozen=True)
class BackendSpec:
    opener: str
    """``"module:function"`` that opens it."""
    summary: str
    settings: str | None = None
    """``"module:Model"`` of its own settings, its table ``[backend.<name>]``: a module of
    their own, so that checking a config imports none of the backend's drivers."""
    arguments: tuple[BackendArgument, ...] = ()
    """Its own arguments; each one it needs (no default)."""
    ground_truth: bool = False
    """It knows the true poses (state-feedback runs, contacts)."""
    physical: bool = True
    """Real robots are at stake: a lab program must pass its check before it drives them."""


BACKEND_SPECS: dict[str, BackendSpec] = {
    "twin": BackendSpec(
        "twin.backend:open_twin",
        "the digital twin",
        "twin.settings:TwinSettings",
        ground_truth=True,
        physical=False,
    ),
    "hardware": BackendSpec(
        "hardware.backend:open_hardware",
        "the real table",
        "hardware.settings:HardwareSettings",
        (
            BackendArgument("--serial", "serial_port", "PORT", "the coordinator XBee's serial port"),
            BackendArgument(
                "--camera", "camera_source", "SOURCE", "camera index, device, file or stream URL"
            ),
        ),
    ),
}

BACKENDS: Registry[Callable[[ArenaConfig, BackendOptions], Backend]] = Registry(
    "backend", {name: Entry(spec.opener, settings=spec.settings) for name, spec in BACKEND_SPECS.items()}
)


def has_ground_truth(name: str) -> bool:
    return BACKEND_SPECS[name].ground_truth


def is_physical(name: str) -> bool:
    """Whether the backend drives real robots (:attr:`BackendSpec.physical`)."""
    return BACKEND_SPECS[name].physical


def open_backend(name: str, config: ArenaConfig, options: BackendOptions | None = None) -> Backend:
    return BACKENDS.load(name)(config, options or BackendOptions())
