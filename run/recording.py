"""Rerun recordings of runs, saved to ``.rrd`` files (``rerun FILE`` opens them).

Rerun's 2-D views are y-down, so table points are logged as (x, -y): the
table then shows as the camera sees it, lower-left corner at the bottom left.

Each recording stream runs two native threads of rerun's (its chunk batcher and its
sink's); rerun's Python bindings keep every stream in a list of their own, and drop
those no Python object refers to only when asked to
(``flush_and_cleanup_orphaned_recordings``, which ``rr.init`` calls). Dropping the last
reference, or ``disconnect()``, leaves the threads running: a console that opens a
recording per reset would gain two threads a reset. :meth:`RunRecording.close` therefore
drops the stream and asks for that clean-up.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import numpy as np
import rerun as rr
import rerun_bindings

from stack.config.schema import ArenaConfig
from stack.geometry import obstacle_outline

APPLICATION_ID = "microbot_arena"
TIMELINE = "sim_time"


def to_view(points_m: np.ndarray) -> np.ndarray:
    """Table metres (x, y up) -> rerun view coordinates (x, y down)."""
    p = np.asarray(points_m, dtype=float).reshape(-1, 2)
    return np.column_stack([p[:, 0], -p[:, 1]])


class RecordingClosed(RuntimeError):
    """Something was logged to a recording after :meth:`RunRecording.close`."""


class RunRecording:
    """One run's rerun recording stream, open from construction to :meth:`close` (which
    every way out of a run must reach: it finishes the file and ends the stream's threads)."""

    def __init__(self, path: Path, config: ArenaConfig, name: str, mode: str = "save") -> None:
        """``mode``: "save" writes ``path``; "serve" streams to viewers (``rerun --connect``)."""
        if mode not in ("save", "serve"):
            raise ValueError(f"a recording's mode is 'save' or 'serve', not {mode!r}")
        self.path = Path(path)
        self._stream: rr.RecordingStream | None = rr.RecordingStream(APPLICATION_ID)
        try:
            if mode == "serve":
                self.url = self._rec.serve_grpc()
            else:
                self._rec.save(self.path)
            self._rec.send_recording_name(name)
            self._log_table(config)
        except BaseException:
            self.close()
            raise

    @property
    def closed(self) -> bool:
        return self._stream is None

    @property
    def _rec(self) -> rr.RecordingStream:
        if self._stream is None:
            raise RecordingClosed(f"the recording {self.path} is closed: nothing more can be logged to it")
        return self._stream

    def _log_table(self, config: ArenaConfig) -> None:
        w, h = config.table.width_m, config.table.height_m
        border = np.array([[0, 0], [w, 0], [w, h], [0, h], [0, 0]])
        self._rec.log("table/border", rr.LineStrips2D([to_view(border)]), static=True)
        outlines = [obstacle_outline(o) for o in config.scenario.obstacles]
        if outlines:
            closed = [to_view(np.vstack([o, o[:1]])) for o in outlines]
            self._rec.log("table/obstacles", rr.LineStrips2D(closed, colors=[40, 40, 40]), static=True)
        goals = [r.goal_xy_m for r in config.scenario.robots if r.goal_xy_m is not None]
        if goals:
            self._rec.log(
                "table/goals",
                rr.Points2D(to_view(np.array(goals)), radii=0.01, colors=[220, 40, 40]),
                static=True,
            )

    def set_time(self, t_s: float) -> None:
        self._rec.set_time(TIMELINE, duration=t_s)

    def send_frames(self, times_s: Sequence[float], jpegs: Sequence[bytes]) -> None:
        """JPEG-encoded camera frames over time (:func:`encode_frame`), in one message."""
        self._rec.send_columns(
            "camera/image",
            indexes=[rr.TimeColumn(TIMELINE, duration=np.asarray(times_s, dtype=float))],
            columns=rr.EncodedImage.columns(blob=list(jpegs), media_type=["image/jpeg"] * len(jpegs)),
        )

    def name_series(self, entity: str, names: Sequence[str]) -> None:
        """The names of an entity's lines (one per column of what :meth:`send_series` sends)."""
        self._rec.log(entity, rr.SeriesLines(names=list(names)), static=True)

    def send_series(self, entity: str, times_s: np.ndarray, values: np.ndarray) -> None:
        """Time series, many samples in one message: ``values`` (T,) for one line, or (T, L)
        for L lines at once (NaN where a line has no sample)."""
        lines = 1 if values.ndim == 1 else values.shape[1]
        self._rec.send_columns(
            entity,
            indexes=[rr.TimeColumn(TIMELINE, duration=times_s)],
            columns=rr.Scalars.columns(scalars=values.reshape(-1)).partition([lines] * len(times_s)),
        )

    def send_poses(
        self,
        entity: str,
        times_s: Sequence[float],
        samples: Sequence[tuple[Sequence[int], np.ndarray]],
        arrow_m: float = 0.04,
    ) -> None:
        """Robot poses over time as labelled points with heading arrows, in one message per
        entity: ``samples`` holds, for each time, the robots' ids and their (N, 3) poses."""
        lengths = [len(ids) for ids, _ in samples]
        poses = np.concatenate([p for _, p in samples]).reshape(-1, 3)
        at = to_view(poses[:, :2])
        heading = to_view(arrow_m * np.column_stack([np.cos(poses[:, 2]), np.sin(poses[:, 2])]))
        labels = [str(i) for ids, _ in samples for i in ids]
        times = [rr.TimeColumn(TIMELINE, duration=np.asarray(times_s, dtype=float))]
        self._rec.send_columns(
            entity,
            indexes=times,
            columns=rr.Points2D.columns(positions=at, radii=np.full(len(at), 0.01), labels=labels).partition(
                lengths
            ),
        )
        self._rec.send_columns(
            entity + "/heading",
            indexes=times,
            columns=rr.Arrows2D.columns(origins=at, vectors=heading).partition(lengths),
        )

    def log_outlines(
        self, entity: str, outlines: Sequence[np.ndarray], color=(220, 30, 30), static: bool = True
    ) -> None:
        closed = [to_view(np.vstack([o, o[:1]])) for o in outlines if len(o) >= 2]
        if closed:
            self._rec.log(entity, rr.LineStrips2D(closed, colors=[color]), static=static)

    def log_route(self, entity: str, route: np.ndarray, color=(0, 90, 220)) -> None:
        self._rec.log(entity, rr.LineStrips2D([to_view(route)], colors=[color]))

    def log_tree(self, entity: str, nodes: np.ndarray, parents: np.ndarray) -> None:
        children = np.flatnonzero(parents >= 0)
        if len(children):
            segments = np.stack([to_view(nodes[parents[children]]), to_view(nodes[children])], axis=1)
            self._rec.log(entity, rr.LineStrips2D(segments, colors=[[150, 200, 150]], radii=0.0005))

    def log_event(self, entity: str, text: str) -> None:
        self._rec.log(entity, rr.TextLog(text))

    def flush(self) -> None:
        """Wait until what was logged has reached the file (or the server); nothing to do once
        closed."""
        if self._stream is not None:
            self._stream.flush()

    def close(self) -> None:
        """Flush, close the file (or the server), and end the stream's native threads (see the
        module's docstring); a second call does nothing."""
        stream, self._stream = self._stream, None
        if stream is None:
            return
        try:
            stream.flush()
            stream.disconnect()
        finally:
            del stream  # the last reference: rerun's list of streams alone holds it now
            rerun_bindings.flush_and_cleanup_orphaned_recordings()


def encode_frame(image: np.ndarray, jpeg_quality: int = 75, width_px: int = 640) -> bytes:
    """A camera frame scaled to ``width_px`` for the viewer, as JPEG (OpenCV only: it lets
    other threads run meanwhile)."""
    import cv2

    h, w = image.shape[:2]
    if w > width_px:
        image = cv2.resize(image, (width_px, round(h * width_px / w)), interpolation=cv2.INTER_AREA)
    ok, jpeg = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, jpeg_quality])
    if not ok:
        raise ValueError(f"a {image.shape} {image.dtype} frame could not be JPEG-encoded")
    return jpeg.tobytes()


class ColumnBatch:
    """Robot poses and camera frames gathered on a loop, sent as columns when :meth:`due`
    (every ``send_every_s`` of wall time: a viewer watching live sees them that fresh, and
    each message costs the loop the same whatever it holds, so a run many times faster
    than real time sends few, large ones)."""

    def __init__(self, recording: RunRecording, send_every_s: float = 1.0) -> None:
        self.recording, self.send_every_s = recording, send_every_s
        self._poses: dict[str, tuple[list[float], list[tuple[Sequence[int], np.ndarray]]]] = {}
        """Entity -> the times and (ids, poses) samples not sent yet."""
        self._frames: list[tuple[float, bytes | Future[bytes]]] = []
        """JPEG frames (or their encoding under way), not sent yet, in order."""
        self._sent_wall_s = time.perf_counter()

    def poses(self, entity: str, t_s: float, ids: Sequence[int], poses: np.ndarray) -> None:
        times, samples = self._poses.setdefault(entity, ([], []))
        times.append(t_s)
        samples.append((list(ids), np.array(poses, dtype=float)))

    def frame(self, t_s: float, jpeg: bytes | Future[bytes]) -> None:
        self._frames.append((t_s, jpeg))

    def due(self) -> bool:
        return time.perf_counter() - self._sent_wall_s >= self.send_every_s

    def send(self, wait: bool = False) -> None:
        """Send the poses and the encoded frames gathered since the last time (with ``wait``,
        every frame, once encoded)."""
        self._sent_wall_s = time.perf_counter()
        for entity, (times, samples) in self._poses.items():
            if samples:
                self.recording.send_poses(entity, times, samples)
                times.clear()
                samples.clear()
        done = 0
        while done < len(self._frames) and (wait or _ready(self._frames[done][1])):
            done += 1
        if done:
            sent, self._frames = self._frames[:done], self._frames[done:]
            self.recording.send_frames([t for t, _ in sent], [_bytes(jpeg) for _, jpeg in sent])


def _ready(jpeg: bytes | Future[bytes]) -> bool:
    return not isinstance(jpeg, Future) or jpeg.done()


def _bytes(jpeg: bytes | Future[bytes]) -> bytes:
    return jpeg.result() if isinstance(jpeg, Future) else jpeg


SERIES = ("heading_error_deg", "position_error_mm", "left_rpm", "right_rpm")
"""The fleet's time series in a recording: ``robots/<name>``, a line per robot (named "robot
<id>"), so that a send costs four messages whatever the fleet's size (one a robot and series
was 3 ms a tick at 100 robots)."""


class RecordingListener:
    """Logs a mission's events to a :class:`RunRecording`, at the rate a viewer needs:
    poses ``pose_hz`` times a simulated second, each robot's error and wheel series and
    every ``frame_every``-th camera frame (JPEG-encoded on a worker thread, off the
    loop's), gathered on the loop and sent as columns every ``send_every_s`` of wall
    time (:class:`ColumnBatch`); routes and trees as they are planned, holds as they
    open and close.
    :meth:`close` sends what is left.

    ``truth``: the backend's ground truth, logged beside what the stack saw."""

    def __init__(
        self,
        recording: RunRecording,
        ids: Sequence[int],
        *,
        truth=None,
        frame_every: int = 10,
        pose_hz: float = 10.0,
        send_every_s: float = 1.0,
    ) -> None:
        self.recording = recording
        self.ids = list(ids)
        self.truth = truth
        self.frame_every = max(frame_every, 1)
        self.pose_period_s = 1.0 / pose_hz
        self._next_pose_s = -np.inf
        self._batch = ColumnBatch(recording, send_every_s)
        self._times: list[float] = []
        self._index = {rid: k for k, rid in enumerate(self.ids)}
        self._samples: list[np.ndarray] = []
        """A tick's (N, 4) heading error [rad], distance from the route [m] and wheel speeds
        [rpm], a row per robot (NaN for one the tick had no row of), not sent yet."""
        for name in SERIES:
            recording.name_series(f"robots/{name}", [f"robot {rid}" for rid in self.ids])
        self._encoder = ThreadPoolExecutor(max_workers=1, thread_name_prefix="recording-jpeg")

    def subscribe(self, bus) -> None:
        from stack.runtime.events import HoldChanged, RoutePlanned, Ticked

        bus.subscribe(self.on_tick, Ticked)
        bus.subscribe(self.on_route, RoutePlanned)
        bus.subscribe(self.on_hold, HoldChanged)

    def on_tick(self, event) -> None:
        if event.rows:
            self._times.append(event.t_s)
            sample = np.full((len(self.ids), len(SERIES)), np.nan)
            rows = event.rows.values()
            sample[[self._index[rid] for rid in event.rows]] = [
                (r.heading_error_rad, r.position_error_m, r.left_rpm, r.right_rpm) for r in rows
            ]
            self._samples.append(sample)
        if event.frame is not None and event.frame.index % self.frame_every == 0:
            self._batch.frame(event.t_s, self._encoder.submit(encode_frame, event.frame.image))
        if event.t_s >= self._next_pose_s - 1e-9:  # on the rate's grid, not drifting behind it
            due = self._next_pose_s + self.pose_period_s
            self._next_pose_s = due if due > event.t_s else event.t_s + self.pose_period_s
            if self.truth is not None:
                self._batch.poses("table/robots/truth", event.t_s, self.ids, self.truth())
            else:
                self._batch.poses("table/robots/estimate", event.t_s, self.ids, event.poses)
            observation = event.observation
            if observation is not None and observation.robots:
                seen = sorted(observation.robots)
                poses = np.array([observation.robots[i].as_array() for i in seen])
                self._batch.poses("table/robots/seen", event.t_s, seen, poses)
        if self._batch.due():
            self._send()

    def _send(self, wait: bool = False) -> None:
        """Send the series, poses and encoded frames gathered since the last time (with
        ``wait``, every frame, once encoded)."""
        if self._times:
            times = np.array(self._times)
            values = np.stack(self._samples)  # (T, N, 4)
            values[:, :, 0] = np.degrees(values[:, :, 0])
            values[:, :, 1] *= 1e3
            for k, name in enumerate(SERIES):
                self.recording.send_series(f"robots/{name}", times, np.ascontiguousarray(values[:, :, k]))
            self._times.clear()
            self._samples.clear()
        self._batch.send(wait)

    def flush(self) -> None:
        """Send everything gathered, waiting for the frames being encoded."""
        self._send(wait=True)

    def close(self) -> None:
        self.flush()
        self._encoder.shutdown(wait=True)

    def on_route(self, event) -> None:
        self.recording.set_time(event.t_s)
        self.recording.log_route(f"table/routes/{event.robot_id}", event.result.route)
        self.recording.log_tree(
            f"table/trees/{event.robot_id}", event.result.tree_nodes, event.result.tree_parents
        )

    def on_hold(self, event) -> None:
        hold = event.hold
        self.recording.set_time(event.t_s)
        what = "held" if hold.end_s is None else f"released ({hold.ended_by})"
        by = f" by {list(hold.by)}" if hold.by else ""
        self.recording.log_event(
            "events/holds", f"robot {hold.robot_id} {what}: {hold.reason.name.lower()}{by}"
        )
