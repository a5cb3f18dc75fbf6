"""``arena twin render``, ``arena twin drive``, ``arena twin replay`` and ``arena twin fit``: look
at and drive the digital twin, replay a run on it, and fit it to runs."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING

from arena.arguments import add_profile_argument, positive, seed, whole
from arena.errors import UsageError
from arena.run_folders import image_file, output_folder, write_image
from stack.config.paths import DEFAULT_SCENARIO

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig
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

    replay = sub.add_parser(
        "replay",
        help="replay a run's wheel commands on the twin, open loop; how far its poses go from the run's",
    )
    replay.add_argument(
        "run", type=Path, metavar="RUN", help="the run's folder (summary.json, robot_<id>.csv)"
    )
    replay.add_argument(
        "--config",
        metavar="SCENARIO",
        help="the run's scenario, name or TOML file (default: its summary's name)",
    )
    add_profile_argument(replay)
    replay.add_argument(
        "--closed-loop",
        action="store_true",
        help="also run the scenario, controller and safety filter on the twin: its figures beside the run's",
    )
    replay.add_argument("--json", action="store_true", help="print every figure as one JSON object")
    replay.add_argument(
        "--plot", type=Path, metavar="PNG", help="draw the run's tracks and the twin's over the table"
    )
    replay.add_argument(
        "--rrd", type=Path, metavar="FILE", help="write a rerun recording of both tracks on one timeline"
    )
    replay.set_defaults(handler=run_replay)

    fit = sub.add_parser(
        "fit",
        help="fit the twin's wheels, wheel lag, dead band and pose latency to runs; write them as a profile",
    )
    fit.add_argument(
        "runs", nargs="+", type=Path, metavar="RUN", help="run folders (summary.json, robot_<id>.csv)"
    )
    fit.add_argument(
        "--out", type=Path, required=True, metavar="PROFILE", help="the profile to write (.toml)"
    )
    fit.add_argument(
        "--config",
        metavar="SCENARIO",
        help="the runs' scenario, name or TOML file (default: the first run's summary's name)",
    )
    add_profile_argument(fit)
    fit.add_argument("--force", action="store_true", help="write over --out if it exists")
    fit.add_argument("--json", action="store_true", help="print the fit as one JSON object")
    fit.set_defaults(handler=run_fit)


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


def run_config(folder: Path, summary: dict, scenario: str | None, profile: str | None) -> ArenaConfig:
    """The run's scenario (``scenario``, else its summary's name) with ``profile`` over it."""
    from stack.config import ConfigError, load_config

    name = scenario or summary["scenario"]
    if scenario is None:
        try:
            load_config(name)
        except ConfigError as exc:
            raise UsageError(f"{folder}: the run's scenario: {exc}; give its file (--config FILE)") from None
    return load_config(name, profile=profile)


def run_replay(args: argparse.Namespace) -> int:
    """The run's commands replayed on the twin of its scenario with ``--profile`` over it (the
    run's own profile is not laid over it: that is what the replay puts to the test)."""
    from run.closed_loop import NotTheTwins, replay_closed_loop
    from run.run_logs import RunLogError, read_robot_logs, read_summary
    from twin.replay import replay_open_loop

    for option, path, suffix in (("--plot", args.plot, ".png"), ("--rrd", args.rrd, ".rrd")):
        if path is not None and path.suffix != suffix:
            raise UsageError(f"{option} {path}: expected a {suffix} file")
    folder: Path = args.run
    try:
        summary = read_summary(folder)
        config = run_config(folder, summary, args.config, args.profile)
        logs = read_robot_logs(folder)
    except RunLogError as exc:
        raise UsageError(str(exc)) from None
    try:
        result = replay_open_loop(config, logs, seed=summary["seed"])
    except ValueError as exc:
        raise UsageError(f"{folder}: {exc}") from None
    figures = {
        "run": str(folder),
        "scenario": config.scenario.name,
        "seed": summary["seed"],
        "run_backend": summary.get("backend"),
        "run_profile": summary.get("profile"),
        "profile": args.profile,
        "run_duration_s": summary.get("duration_s"),
        "run_wall_s": summary.get("wall_s"),
        "open_loop": result.as_json(),
    }
    if args.closed_loop:
        try:
            figures["closed_loop"] = replay_closed_loop(config, summary)
        except NotTheTwins as exc:
            raise UsageError(str(exc)) from None
    if args.plot is not None or args.rrd is not None:
        from twin.replay_views import draw_overlay, record_overlay

        if args.plot is not None:
            draw_overlay(args.plot, config, logs, result)
        if args.rrd is not None:
            record_overlay(args.rrd, config, logs, result)
    if args.json:
        print(json.dumps(figures))
        return 0
    twin = config.scenario.name + (f" with {args.profile}" if args.profile else "")
    print(
        f"replayed {folder} open loop on the twin of {twin} in {result.wall_s:.2f} s "
        f"({result.sim_s:.1f} s simulated; the run: {summary.get('wall_s')} s wall)"
    )
    for rid, robot in sorted(result.robots.items()):
        if robot.drive_s is None:
            print(f"  robot {rid}: never told to move")
            continue
        print(
            f"  robot {rid}: over its drive ({robot.drive_s[0]:.2f}-{robot.drive_s[1]:.2f} s) position RMSE "
            f"{robot.position_rmse_mm:.3f} mm (max {robot.max_position_error_mm:.3f}, final "
            f"{robot.final_position_error_mm:.3f}), heading RMSE {robot.heading_rmse_deg:.3f} deg"
        )
    if result.position_rmse_mm is not None and result.heading_rmse_deg is not None:
        print(
            f"  every robot: position RMSE {result.position_rmse_mm:.3f} mm, "
            f"heading RMSE {result.heading_rmse_deg:.3f} deg"
        )
    if args.closed_loop:
        closed = figures["closed_loop"]
        print(f"closed loop on the twin in {closed['wall_s']:.2f} s: {closed['ended_by']}")
        for rid, robot in closed["robots"].items():
            print(
                f"  robot {rid}: "
                + ", ".join(f"{name} {pair['run']} (twin {pair['twin']})" for name, pair in robot.items())
            )
    return 0


def run_fit(args: argparse.Namespace) -> int:
    """The runs fitted at once (:func:`twin.fit.fit_table`) on the twin of the first run's
    scenario with ``--profile`` over it; the fit written as a profile."""
    from run.run_logs import RunLogError, read_robot_logs, read_summary
    from twin.fit import FitError, fit_table
    from twin.fit_model import FitRun
    from twin.fit_profile import profile_toml
    from twin.physics import TwinWorld

    out: Path = args.out
    if out.suffix != ".toml":
        raise UsageError(f"--out {out}: expected a .toml file")
    if out.exists() and not args.force:
        raise UsageError(f"--out {out}: exists (--force writes over it)")
    try:
        summaries = [read_summary(folder) for folder in args.runs]
        runs = [FitRun(str(folder), read_robot_logs(folder)) for folder in args.runs]
    except RunLogError as exc:
        raise UsageError(str(exc)) from None
    config = run_config(args.runs[0], summaries[0], args.config, args.profile)
    scenarios = {s["scenario"] for s in summaries}
    if args.config is None and len(scenarios) > 1:
        raise UsageError(
            f"the runs are of scenarios {', '.join(sorted(scenarios))}: "
            "give the one whose robots they drove (--config)"
        )
    try:
        fit = fit_table(config, runs, step_s=TwinWorld(config).step_s)
    except FitError as exc:
        raise UsageError(str(exc)) from None
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(profile_toml(fit, scenario=config.scenario.name), encoding="utf-8")
    if args.json:
        print(json.dumps({"out": str(out), **fit.as_json()}))
        return 0
    lag, latency = fit.motor_time_constant_s, fit.pose_latency_s
    print(
        f"fitted the twin to {len(runs)} run(s) in {fit.wall_s:.1f} s: the model's position misfit "
        f"{fit.rms_before_mm:.2f} mm -> {fit.rms_after_mm:.2f} mm over {fit.samples} poses; wrote {out}"
    )
    print(f"  wheel lag {lag.value * 1e3:.1f} ms, pose latency {latency.value * 1e3:.1f} ms")
    for rid, (left, right) in sorted(fit.wheel_rim.items()):
        print(f"  robot {rid}: wheels' radius x gain over the nominal {left.value:.4f}, {right.value:.4f}")
    for key, why in fit.not_identified.items():
        print(f"  not identified: {key}: {why}")
    assumed = _assumed_pose_latency_s(summaries)
    if assumed is not None and latency.value - assumed > 1.0 / config.camera.fps:
        print(
            f"  the runs took their poses as {assumed * 1e3:.0f} ms old, the table's are "
            f"{latency.value * 1e3:.0f} ms: lay {out} over the table's runs too "
            "(arena run --backend hardware --profile ...) and the controllers predict over that age"
        )
    return 0


def _assumed_pose_latency_s(summaries: list[dict]) -> float | None:
    """The pose latency the runs' stack took its camera to have (the largest), where they say."""
    said = [s.get("timing", {}).get("configured", {}).get("pose_latency_s") for s in summaries]
    known = [float(v) for v in said if isinstance(v, int | float)]
    return max(known) if known else None
