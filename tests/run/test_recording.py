"""The run recording: what the listener gathers on the loop reaches the file, whole and in
order, however it is batched."""

from __future__ import annotations

import os

import numpy as np
import pytest
import rerun

from run.recording import RecordingClosed, RecordingListener, RunRecording
from stack.config import load_config
from stack.messages import Frame
from stack.runtime.events import Ticked
from stack.runtime.records import TickRow

CONFIG = load_config("four_robots")


def native_threads() -> int:
    """Every thread of this process, rerun's native ones too (``threading`` sees only Python's)."""
    return len(os.listdir("/proc/self/task"))


def row(t_s: float, k: int) -> TickRow:
    return TickRow(
        t_s, 0.1 * k, 0.2, 0.0, 0.0, 0.3, 0.2, 0.1, 0.05 * k, 0.001, 0.02, 0.1, 10.0 + k, 12.0, "running", ""
    )


def scalars(path, entity: str) -> list[list[float]]:
    """Every row's scalars of ``entity``, in file order (its time-less rows left out)."""
    out: list[list[float]] = []
    for chunk in rerun.chunk.RrdReader(path).stream():
        if str(chunk.entity_path) == entity and not chunk.is_static:
            out += chunk.to_record_batch().column("Scalars:scalars").to_pylist()
    return out


def entity_rows(path) -> dict[str, list]:
    """Entity -> how many rows it has over time (static ones left out)."""
    out: dict[str, list] = {}
    for chunk in rerun.chunk.RrdReader(path).stream():
        if chunk.is_static:
            continue
        out.setdefault(str(chunk.entity_path), []).append(chunk.num_rows)
    return {entity: sum(rows) for entity, rows in out.items()}


def test_every_tick_pose_sample_and_kept_frame_is_in_the_file(tmp_path):
    ids = [1, 2]
    recording = RunRecording(tmp_path / "run.rrd", CONFIG, name="test")
    truth = np.array([[0.1, 0.2, 0.0], [0.5, 0.4, 1.0]])
    # send_every_s=0: a message each tick, the most batches there can be
    listener = RecordingListener(recording, ids, truth=lambda: truth, frame_every=5, send_every_s=0.0)
    image = np.full((72, 128), 120, np.uint8)
    ticks = 60
    for k in range(ticks):
        t = k / 30
        listener.on_tick(Ticked(t, k, truth, {rid: row(t, rid) for rid in ids}, frame=Frame(image, t, k)))
    listener.close()
    recording.close()
    rows = entity_rows(tmp_path / "run.rrd")
    assert rows["/robots/left_rpm"] == rows["/robots/right_rpm"] == ticks
    # a line per robot, in the order of ids: robot k's left wheel at 10 + k rpm (row())
    assert scalars(tmp_path / "run.rrd", "/robots/left_rpm") == [[11.0, 12.0]] * ticks
    assert rows["/camera/image"] == ticks // 5
    # poses 10 times a simulated second: every third of the 30 Hz ticks
    assert rows["/table/robots/truth"] == rows["/table/robots/truth/heading"] == 20


def test_a_slow_batch_holds_everything_until_close(tmp_path):
    ids = [1]
    recording = RunRecording(tmp_path / "run.rrd", CONFIG, name="test")
    poses = np.array([[0.1, 0.2, 0.0]])
    listener = RecordingListener(recording, ids, frame_every=1, send_every_s=3600.0)
    for k in range(10):
        listener.on_tick(
            Ticked(k / 30, k, poses, {1: row(k / 30, 1)}, frame=Frame(np.zeros((8, 8), np.uint8), k / 30, k))
        )
    listener.close()
    recording.close()
    rows = entity_rows(tmp_path / "run.rrd")
    assert rows["/robots/heading_error_deg"] == 10 and rows["/camera/image"] == 10
    assert rows["/table/robots/estimate"] == 4  # at 0, 0.1, 0.2 and 0.3 s


def test_a_robot_without_a_row_on_a_tick_has_a_gap_in_its_line(tmp_path):
    ids = [1, 2]
    recording = RunRecording(tmp_path / "run.rrd", CONFIG, name="test")
    listener = RecordingListener(recording, ids, send_every_s=0.0)
    poses = np.zeros((2, 3))
    for k in range(4):  # robot 2 starts on the third tick
        rows = {rid: row(k / 30, rid) for rid in ids if rid == 1 or k >= 2}
        listener.on_tick(Ticked(k / 30, k, poses, rows))
    listener.close()
    recording.close()
    left = scalars(tmp_path / "run.rrd", "/robots/left_rpm")
    assert [v[0] for v in left] == [11.0] * 4 and [v[1] for v in left][2:] == [12.0, 12.0]
    assert all(np.isnan(v[1]) for v in left[:2])
    heading = scalars(tmp_path / "run.rrd", "/robots/heading_error_deg")
    assert heading[0][0] == np.degrees(0.05)  # sent in degrees (row(): 0.05 rad for robot 1)
    names = [
        chunk.to_record_batch().column("SeriesLines:names").to_pylist()
        for chunk in rerun.chunk.RrdReader(tmp_path / "run.rrd").stream()
        if str(chunk.entity_path) == "/robots/left_rpm" and chunk.is_static
    ]
    assert names == [[["robot 1", "robot 2"]]]


def test_closing_a_recording_ends_its_native_threads_and_finishes_its_file(tmp_path):
    first = RunRecording(tmp_path / "0.rrd", CONFIG, name="warm-up")  # rerun's pools: started once
    first.close()
    before = native_threads()
    for k in range(1, 9):
        recording = RunRecording(tmp_path / f"{k}.rrd", CONFIG, name=f"run {k}")
        assert native_threads() >= before + 2  # its chunk batcher and its sink, while open
        recording.set_time(0.5)
        recording.log_event("events/holds", f"run {k}")
        recording.close()
        assert native_threads() <= before, k
    texts = [
        chunk.to_record_batch().column("TextLog:text").to_pylist()
        for chunk in rerun.chunk.RrdReader(tmp_path / "8.rrd").stream()
        if str(chunk.entity_path) == "/events/holds"
    ]
    assert texts == [[["run 8"]]]  # one chunk, one row, one text


def test_a_closed_recording_refuses_what_is_logged_and_closes_once(tmp_path):
    recording = RunRecording(tmp_path / "run.rrd", CONFIG, name="test")
    recording.close()
    assert recording.closed
    recording.flush()
    recording.close()
    with pytest.raises(RecordingClosed, match=r"run\.rrd is closed: nothing more can be logged"):
        recording.log_event("events/holds", "too late")


def test_a_recording_mode_that_is_neither_save_nor_serve_is_refused(tmp_path):
    with pytest.raises(ValueError, match="'save' or 'serve', not 'stream'"):
        RunRecording(tmp_path / "run.rrd", CONFIG, name="test", mode="stream")
