"""The Ray a sweep's cells (a soak's episodes) run on, as ``--ray [ADDRESS]`` asks.

``--ray ADDRESS`` joins the cluster there (``auto``: Ray's own search, ``RAY_ADDRESS`` and
then the Ray ``ray start`` started on this machine). ``--ray`` alone starts a Ray of this
process's own, of ``--workers`` CPUs (every core by default), and stops it at the end: it
never joins a Ray that happens to run on the machine, or the one ``RAY_ADDRESS`` names, whose
cores, code and other work are not what the command line asked for. A process that runs Ray
already (a notebook, a test's driver) keeps its Ray, and nothing here shuts it down.

Ray is the optional ``cluster`` extra.

An address is knocked on before Ray is asked to join it: Ray's own connect to a port where
nothing listens went on retrying, with a warning every 5 s, until it was stopped 7 minutes on.
"""

from __future__ import annotations

import logging
import socket
from dataclasses import dataclass
from typing import Any

from arena.errors import UsageError


@dataclass(frozen=True)
class RayConnection:
    ray: Any
    """The ``ray`` module, initialised."""
    started_here: bool
    """Ray was initialised here (a Ray of its own, or a cluster joined), and :meth:`close`
    stops it; False: the process ran Ray already, and keeps it."""
    own: bool
    """A Ray of this process's own, started for it (``--ray`` with no address)."""
    address: str
    """Where the tasks go: the address asked for, or (none, or ``auto``) the Ray's own."""
    workers: int
    """Tasks at once: ``workers`` if asked (at most the cluster's CPUs), else its CPUs."""
    nodes: int
    """The cluster's live nodes when it was joined."""

    def where(self) -> str:
        """Where the tasks run, as the commands say it."""
        whose = "started here" if self.own else "joined"
        return f"Ray at {self.address} ({whose}): {self.workers} workers on {self.nodes} node(s)"

    def close(self) -> None:
        if self.started_here and self.ray.is_initialized():
            self.ray.shutdown()


KNOCK_S = 5.0
"""How long a head's port may take to accept a connection before the address is refused."""


def unreachable(address: str, timeout_s: float = KNOCK_S) -> str | None:
    """Why nothing accepts a connection at ``address`` (``HOST:PORT``, or Ray client's
    ``ray://HOST:PORT``), or None where something does."""
    host, colon, port = address.removeprefix("ray://").rpartition(":")
    if not colon or not host or not port.isdigit():
        return "an address is HOST:PORT (the head's, as `ray start --head` prints it), or auto"
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s):
            return None
    except OSError as exc:  # refused, timed out, no such host
        return f"nothing answers at {host}:{port}: {exc.strerror or exc}"


def connect_ray(address: str | None, workers: int | None) -> RayConnection:
    """Ray initialised as ``--ray [ADDRESS]`` asks (``address`` None or empty: a Ray of its
    own, of ``workers`` CPUs); a cluster that is not there is a :class:`UsageError`."""
    try:
        import ray
    except ImportError:
        raise UsageError('--ray needs Ray: pip install -e ".[cluster]"') from None
    started_here = not ray.is_initialized()
    if started_here:
        options: dict[str, Any] = {"logging_level": logging.WARNING, "log_to_driver": False}
        if address:
            why = None if address == "auto" else unreachable(address)
            if why is not None:
                raise UsageError(f"--ray {address}: no Ray cluster there ({why})")
            try:
                ray.init(address=address, **options)
            except ConnectionError as exc:
                raise UsageError(f"--ray {address}: no Ray cluster there ({exc})") from None
        else:  # "local": a new Ray, whatever runs here already (a bare ray.init() would join it)
            ray.init(address="local", num_cpus=workers, include_dashboard=False, **options)
    cores = int(ray.cluster_resources().get("CPU", 1))
    return RayConnection(
        ray=ray,
        started_here=started_here,
        own=started_here and not address,
        address=address if address and address != "auto" else ray.get_runtime_context().gcs_address,
        workers=min(workers, cores) if workers else cores,
        nodes=sum(1 for node in ray.nodes() if node.get("Alive")),
    )
