"""The backends, by the names ``arena run --backend`` and the console use.

Each entry is a function ``(config, BackendOptions) -> Backend``
(:mod:`stack.runtime.backend`); the twin's and the hardware's modules are
imported only when their backend is opened.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from stack.registry import Registry
from stack.runtime.backend import BackendOptions

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig
    from stack.runtime.backend import Backend

BACKENDS: Registry[Callable[[ArenaConfig, BackendOptions], Backend]] = Registry(
    "backend",
    {
        "twin": "twin.backend:open_twin",
        "hardware": "hardware.backend:open_hardware",
    },
)


def open_backend(name: str, config: ArenaConfig, options: BackendOptions | None = None) -> Backend:
    return BACKENDS.load(name)(config, options or BackendOptions())
