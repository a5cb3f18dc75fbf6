"""A soak on a Ray cluster of two one-core nodes on this machine, one node killed while
episodes run on it, in a process of its own (a process that has run Ray is no parent to fork
pool workers from): ``python -m tests.arena.soak_cluster FOLDER EPISODES``.

Each episode (:data:`tests.arena.soak_cells.HELD_SOAK`, in place of the soak's cell kind)
tells an actor on the head node that it started, and on which node, then waits for the actor
to let it go. Once an episode runs on every node, a node other than the head's is killed
outright, with its processes, and then every episode is let go; the soak goes on to its end.
What the actor saw goes to ``FOLDER/../cluster.json``: each start (seed, node), the nodes and
the one killed. The process exits with the soak's status.
"""

from __future__ import annotations

import asyncio
import json
import sys
import threading
from pathlib import Path
from typing import Any

from tests.arena.soak_cells import EPISODES_ACTOR, WAIT_S

NODES = 2


class Episodes:
    """The test's view of the cluster's episodes (an asynchronous Ray actor, on the head)."""

    def __init__(self) -> None:
        self.starts: list[tuple[int, str]] = []
        self._spread = asyncio.Event()
        self._released = asyncio.Event()

    async def started(self, seed: int, node: str) -> None:
        self.starts.append((seed, node))
        if len({n for _, n in self.starts}) >= NODES:
            self._spread.set()

    async def held(self) -> None:
        await self._released.wait()

    async def spread(self) -> list[tuple[int, str]]:
        """The starts so far, once an episode has started on every node."""
        await self._spread.wait()
        return list(self.starts)

    async def release(self) -> None:
        self._released.set()

    async def seen(self) -> list[tuple[int, str]]:
        return list(self.starts)


def kill_a_node_mid_soak(cluster: Any, episodes: Any, killed: list[str]) -> None:
    """Once an episode runs on every node, kill a worker node outright; then let all go."""
    import ray

    busy = {node for _, node in ray.get(episodes.spread.remote(), timeout=WAIT_S)}
    victim = next(node for node in cluster.worker_nodes if node.node_id in busy)
    killed.append(victim.node_id)
    cluster.remove_node(victim, allow_graceful=False)
    ray.get(episodes.release.remote())


def main(folder: Path, episodes_asked: int) -> int:
    import ray
    from ray.cluster_utils import Cluster

    from arena.cli import main as arena
    from arena.sweep.cells.registry import CELL_KINDS

    CELL_KINDS.add("soak", "tests.arena.soak_cells:HELD_SOAK", replace=True)
    # a dead node found in some five seconds, not the default's fifteen or more (and not so
    # soon that a node slow on a loaded machine is taken for dead)
    health = {"health_check_period_ms": 1000, "health_check_failure_threshold": 5}
    cluster = Cluster(
        initialize_head=True,
        head_node_args={
            "num_cpus": 1,
            "resources": {"head": 1},
            "include_dashboard": False,
            "_system_config": health,
        },
        enable_token_auth=False,
    )
    assert cluster.head_node is not None
    try:
        for _ in range(NODES - 1):
            cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        ray.init(address=cluster.address, log_to_driver=False)
        actor: Any = (
            ray.remote(Episodes).options(name=EPISODES_ACTOR, num_cpus=0, resources={"head": 0.01}).remote()
        )
        nodes = [cluster.head_node.node_id, *(node.node_id for node in cluster.worker_nodes)]
        killed: list[str] = []
        killer = threading.Thread(target=kill_a_node_mid_soak, args=(cluster, actor, killed), daemon=True)
        killer.start()
        status = arena(
            ["soak", "four_robots", "--episodes", str(episodes_asked), "--ray", cluster.address]
            + ["--out", str(folder), "--no-progress"]
        )
        killer.join(timeout=WAIT_S)
        report = {"starts": ray.get(actor.seen.remote()), "nodes": nodes, "killed": killed}
        (folder.parent / "cluster.json").write_text(json.dumps(report))
        return status
    finally:
        ray.shutdown()
        cluster.shutdown()


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]), int(sys.argv[2])))
