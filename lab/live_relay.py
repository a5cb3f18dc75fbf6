"""A worker's running job seen on its server: the job's live view (:mod:`run.live_view`,
written in the worker's job folder) sent to the server as it changes, under the job's lease,
so the console's Lab panel shows a job on any table as it shows one on the server's own.

A view the server refuses (the lease gone: the heartbeat says why) ends the relay; one it did
not hear (a network hiccup) is sent again at the next change. The relay reads what the view
wrote whole (:func:`run.live_view.write_whole`), so it never sends half a frame.
"""

from __future__ import annotations

import base64
import json
import logging
import threading
from pathlib import Path

from lab.client import LabClient, LabClientError
from run.live_view import LIVE_FRAME, LIVE_STATE

log = logging.getLogger(__name__)

PERIOD_S = 0.5
"""How often the relay looks for a new view [s]: half the live view's own rate (4 Hz)
keeps the server's load small and the panel moving."""


class LiveRelay:
    def __init__(
        self, client: LabClient, job_id: str, lease: str, folder: Path, period_s: float = PERIOD_S
    ) -> None:
        """``folder``: where the job writes its live view (its job folder's ``live``)."""
        self.client, self.job_id, self.lease, self.folder = client, job_id, lease, folder
        self.period_s = period_s
        self.sent = 0
        """Views the server took."""
        self._last: int | None = None
        """The ``st_mtime_ns`` of the last state sent."""
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._loop, name=f"lab-live-{job_id}", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        """Stops after sending the view as it ended (the run's last tick); once."""
        if self._stopping.is_set():
            return
        self._stopping.set()
        self._thread.join()
        self.relay()

    def _loop(self) -> None:
        while not self._stopping.wait(self.period_s):
            if not self.relay():
                return

    def relay(self) -> bool:
        """The view, if it changed since the last one sent; False once the server refuses
        the lease."""
        state = self.folder / LIVE_STATE
        try:
            changed = state.stat().st_mtime_ns
            if changed == self._last:
                return True
            view = json.loads(state.read_bytes())
            frame = self.folder / LIVE_FRAME
            jpeg = base64.b64encode(frame.read_bytes()).decode() if frame.is_file() else None
        except (FileNotFoundError, ValueError):  # not written yet, or moved under us: next time
            return True
        try:
            self.client.post(
                f"/api/worker/jobs/{self.job_id}/live", {"lease": self.lease, "state": view, "frame": jpeg}
            )
        except LabClientError as exc:
            if exc.status == 409:
                return False
            log.warning("job %s: live view not sent: %s", self.job_id, exc)
            return True
        self._last = changed
        self.sent += 1
        return True
