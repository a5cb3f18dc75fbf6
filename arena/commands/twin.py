"""``arena twin render`` and ``arena twin drive``: look at and drive the digital twin."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING

from arena.arguments import positive, seed, whole
from arena.run_folders import image_file, output_folder, write_image
from stack.config.paths import DEFAULT_SCENARIO

if TYPE_CHECKING:
    from stack.messages import Frame


def configure(twin: argparse.ArgumentParser) -> None:
    sub = twin.add_subparsers(dest="twin_command", required=True, metavar="ACTION")

    render = sub.add_parser("render", help="render one camera frame of a scenario")
    render.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO, help="name or TOML file")
    render.add_argument("--out", type=Path, default=Path("frame.png"), help="PNG to write")
    render.add_argument("--seed", type=seed, default=0)
    render.set_defaults(handler=run_render)

    drive = sub.add_parser("drive", help="drive the robots open-loop; write frames and a recording")
    drive.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO, help="name or TOML file")
    drive.add_argument("--duration", type=positive, default=10.0, help="simulated seconds")
    drive.add_argument("--out", type=Path, default=Path("runs/drive"), help="output folder")
    drive.add_argument("--seed", type=seed, default=0)
    drive.add_argument("--frames", type=whole(0, 1000), default=5, help="PNG snapshots to write")
    drive.add_argument(
        "--record-every", type=whole(1, 10_000), default=3, help="log every k-th frame to the recording"
    )
    drive.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    drive.set_defaults(handler=run_drive)


def run_render(args: argparse.Namespace) -> int:
    from stack.config import load_config
    from twin.backend import TwinBackend

    config = load_config(args.scenario)
    image_file(args.out, "--out")
    backend = TwinBackend(config, seed=args.seed)
    frame = backend.camera.read()
    if frame is None:
        frame_image = backend.camera.renderer.render(backend.truth())
    else:
        frame_image = frame.image
    write_image(args.out, frame_image)
    print(
        f"wrote {args.out} ({frame_image.shape[1]}x{frame_image.shape[0]}, scenario {config.scenario.name})"
    )
    return 0


def run_drive(args: argparse.Namespace) -> int:
    import numpy as np
    from tqdm import tqdm

    from run.recording import ColumnBatch, RunRecording, encode_frame
    from stack.config import load_config
    from twin.backend import TwinBackend
    from twin.drive import WanderPattern, drive_open_loop

    config = load_config(args.scenario)
    out: Path = output_folder(args.out, "--out")
    backend = TwinBackend(config, seed=args.seed)
    ids = [int(i) for i in backend.world.ids]
    pattern = WanderPattern.seeded(ids, config.robot.max_wheel_rpm, np.random.default_rng(args.seed))
    recording = RunRecording(out / "recording.rrd", config, name=f"drive {config.scenario.name}")
    snapshot_times = set(np.linspace(0, args.duration, max(args.frames, 1)).round(6))
    snapshot_period = 1.0 / config.camera.fps
    written: list[str] = []

    batch = ColumnBatch(recording)

    def on_frame(frame: Frame) -> None:
        batch.poses("table/robots/truth", frame.t_s, ids, backend.truth())
        if frame.index % max(args.record_every, 1) == 0:
            batch.frame(frame.t_s, encode_frame(frame.image, width_px=frame.image.shape[1]))
        if batch.due():
            batch.send()
        due = [t for t in snapshot_times if abs(t - frame.t_s) <= snapshot_period / 2]
        for t in due:
            snapshot_times.discard(t)
            name = f"frame_{frame.index:05d}.png"
            write_image(out / name, frame.image)
            written.append(name)

    bar = tqdm(
        total=args.duration,
        unit="sim s",
        disable=True if args.no_progress else None,
        bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} sim s [{elapsed}<{remaining}]",
    )

    def on_progress(t_s: float) -> None:
        bar.update(t_s - bar.n)

    result = drive_open_loop(backend, pattern, args.duration, on_frame, on_progress)
    bar.close()
    batch.send()
    for contact in result.contacts:
        recording.set_time(contact.start_s)
        recording.log_event("events/contacts", f"robot {contact.robot_id} touched {contact.other}")
    recording.close()
    summary = {
        "scenario": config.scenario.name,
        "seed": args.seed,
        "duration_s": result.duration_s,
        "frames": result.frames,
        "dropped_frames": result.dropped,
        "wall_s": round(result.wall_s, 3),
        "real_time_factor": round(result.real_time_factor, 2),
        "contacts": [c.as_dict() for c in result.contacts],
        "snapshots": written,
        "recording": "recording.rrd",
    }
    (out / "drive.json").write_text(json.dumps(summary, indent=2))
    print(
        f"drove {len(ids)} robots for {result.duration_s:.1f} s simulated in {result.wall_s:.2f} s "
        f"({result.real_time_factor:.1f}x real time): {result.frames} frames, "
        f"{len(result.contacts)} contacts; wrote {out}/"
    )
    return 0
