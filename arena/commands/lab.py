"""``arena lab``: programs from anyone, checked on the twin, queued for the table.

- ``check PROGRAM [SCENARIO]``: a program (``step(obs)``, see :mod:`lab.contract`) over
  seeded episodes on the twin with the safety filter on; exit 1 if it failed. The verdict
  is printed for a person, or with ``--json`` as one JSON object: ``{"passed", "episodes",
  "contacts", "violations", "warnings", "errors", ...}``.
- ``serve``: the queue (:mod:`lab.server`), running each job on its backend in turn (or
  none itself: ``--workers-only``); ``worker``: a table behind a server's queue, leasing its
  jobs (:mod:`lab.worker`); both in :mod:`arena.commands.lab_tables`.
- ``submit``, ``status``, ``cancel``, ``results``: that server's API (:mod:`lab.client`).
- ``refit``: the twin fitted to the table jobs of the server's last days
  (:mod:`arena.commands.lab_refit`).

With ``--json``, an error is printed on stdout too, as ``{"error": "..."}`` (a script reads
one JSON object either way), besides the usual line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import functools
import json
from collections.abc import Callable
from pathlib import Path

from arena.arguments import add_profile_argument, add_safety_argument, positive, seed, whole
from arena.commands.lab_refit import configure_refit
from arena.commands.lab_tables import configure_tables
from arena.errors import UsageError
from arena.run_folders import check_empty_out
from run.folders import new_run_folder
from stack.config.paths import DEFAULT_SCENARIO


def configure(lab: argparse.ArgumentParser) -> None:
    actions = lab.add_subparsers(dest="lab_command", required=True, metavar="ACTION")
    check = actions.add_parser(
        "check",
        help="run a program on the twin over seeded episodes and judge it",
        description="run a program on the twin over seeded episodes, with the safety filter on, and judge it",
    )
    check.add_argument(
        "program",
        type=Path,
        help="a Python file with step(obs) (and setup(info)), or policy.onnx beside policy.toml",
    )
    check.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO, help="scenario name or TOML file")
    check.add_argument("--episodes", type=whole(1, 10_000), default=3, help="seeded episodes")
    check.add_argument(
        "--faults", default="none", help="fault profile (configs/faults/: none, default, harsh)"
    )
    check.add_argument("--seed", type=seed, default=0, help="the first episode's seed")
    check.add_argument(
        "--duration", type=positive, default=60.0, help="an episode's longest [s] (at most 600)"
    )
    check.add_argument("--feedback", choices=("camera", "truth"), default="camera")
    check.add_argument("--step-budget", type=positive, default=0.1, help="wall time one step may take [s]")
    add_profile_argument(check)
    add_safety_argument(check)
    check.add_argument(
        "--out", type=Path, help="output folder (default runs/lab-check-<program>-<timestamp>)"
    )
    check.add_argument("--json", action="store_true", help="print the verdict as JSON")
    check.set_defaults(handler=_json_errors(run_check))
    configure_tables(actions)
    configure_refit(actions)
    _configure_client(actions)


def _configure_client(actions: argparse._SubParsersAction) -> None:
    def server_arguments(parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--server", required=True, help="the lab server's URL, http://HOST:PORT")
        parser.add_argument("--token", help="your token (a server on this machine needs none)")
        parser.add_argument("--json", action="store_true", help="print the answer as JSON")

    submit = actions.add_parser("submit", help="send a program to a lab server's queue")
    submit.add_argument("program", type=Path, help="a Python file, or policy.onnx beside its policy.toml")
    submit.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO)
    submit.add_argument("--episodes", type=whole(1, 20), default=1, help="the check's episodes")
    submit.add_argument("--duration", type=positive, default=60.0, help="the run's longest [s] (at most 600)")
    submit.add_argument("--faults", default="none", help="the check's fault profile")
    submit.add_argument("--table", help="the table it must run on (a worker's --table; default: any)")
    server_arguments(submit)
    submit.set_defaults(handler=_json_errors(run_client), action="submit")
    for name, what in (("status", "a job's state and place in the queue"), ("cancel", "cancel a job")):
        parser = actions.add_parser(name, help=what)
        parser.add_argument("job_id", metavar="ID")
        server_arguments(parser)
        parser.set_defaults(handler=_json_errors(run_client), action=name)
    results = actions.add_parser("results", help="fetch an ended job's files")
    results.add_argument("job_id", metavar="ID")
    results.add_argument("--out", type=Path, required=True, help="folder to write them into")
    server_arguments(results)
    results.set_defaults(handler=_json_errors(run_client), action="results")


def _json_errors(handler: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
    """``handler``, whose errors with ``--json`` are also one JSON object on stdout."""

    @functools.wraps(handler)
    def run(args: argparse.Namespace) -> int:
        from stack.config import ConfigError

        try:
            return handler(args)
        except (UsageError, ConfigError) as exc:
            if getattr(args, "json", False):
                print(json.dumps({"error": str(exc)}), flush=True)
            raise

    return run


def run_check(args: argparse.Namespace) -> int:
    from lab.check import check_program
    from lab.confinement import Limits
    from stack.config import load_config

    if not args.program.is_file():
        raise UsageError(f"{args.program}: no such program file")
    if args.duration > 600:
        raise UsageError(f"--duration {args.duration:g}: an episode lasts at most 600 s")
    load_config(args.scenario, profile=args.profile, faults=args.faults)  # one line for a bad name, first
    if args.out is not None:
        check_empty_out(args.out, "give another --out")
        out = args.out
        out.mkdir(parents=True, exist_ok=True)
    else:
        out = new_run_folder(Path("runs"), f"lab-check-{args.program.stem}")
    report = check_program(
        args.program,
        args.scenario,
        episodes=args.episodes,
        faults=args.faults,
        seed=args.seed,
        out=out,
        duration_s=args.duration,
        feedback=args.feedback,
        safety=args.safety or "barriers",
        limits=Limits(step_s=args.step_budget),
        profile=args.profile,
    )
    verdict = report.as_json()
    (out / "check.json").write_text(json.dumps(verdict, indent=2))
    if args.json:
        print(json.dumps(verdict))
    else:
        print(describe(verdict, out))
    return 0 if report.passed else 1


def describe(verdict: dict, out: Path) -> str:
    """The verdict for a person: what ran, what passed or failed and why, the figures."""
    lines = [
        f"{verdict['program']} on {verdict['scenario']}: {verdict['episodes']} episodes "
        f"(faults: {verdict['faults']}), {verdict['feedback']}-fed, safety filter {verdict['safety_filter']}",
    ]
    lines.append(
        f"  {'PASSED' if verdict['passed'] else 'FAILED'}: {verdict['robots_home']} of {verdict['robots']} "
        f"robots home, {verdict['contacts']} contacts"
    )
    for v in verdict["violations"]:
        lines.append(f"  episode {v['episode']} (seed {v['seed']}): {v['kind']}: {v['message']}")
    for e in verdict["errors"]:
        lines.append(f"  episode {e['episode']} (seed {e['seed']}): {e['kind']}: {e['message']}")
        lines += ["    " + line for line in e.get("traceback", "").rstrip().splitlines()]
    for w in verdict["warnings"]:
        lines.append(f"  warning: {w}")
    safety, steps = verdict["safety"], verdict["step_ms"]
    dv, dw = 1000 * safety["mean_change_v_m_s"], safety["mean_change_w_rad_s"]
    lines.append(
        f"  the safety filter changed {100 * safety['changed_share']:.1f} % of the program's commands "
        f"(mean |dv| {dv:.1f} mm/s, |dw| {dw:.2f} rad/s)"
    )
    lines.append(
        f"  step: {steps['mean']:.2f} ms mean, {steps['max']:.1f} ms at most "
        f"(budget {steps['budget']:g} ms); checked in {verdict['check_s']:.1f} s"
    )
    lines.append(f"  wrote {out}/ (check.json; each episode's output.txt and scratch/)")
    return "\n".join(lines)


def run_client(args: argparse.Namespace) -> int:
    from lab.client import LabClient, LabClientError

    client = LabClient(args.server, args.token)
    try:
        if args.action == "submit":
            if not args.program.is_file():
                raise UsageError(f"{args.program}: no such program file")
            options = {"episodes": args.episodes, "duration_s": args.duration, "faults": args.faults}
            if args.table:
                options["table"] = args.table
            answer = client.submit(args.program, args.scenario, options)
            text = f"job {answer['id']}: {answer['state']}{_place(answer)}"
        elif args.action == "status":
            answer = client.status(args.job_id)
            text = f"job {answer['id']}: {answer['state']}{_place(answer)}" + (
                f": {answer['reason']}" if answer["reason"] else ""
            )
        elif args.action == "cancel":
            answer = client.cancel(args.job_id)
            text = f"job {answer['id']}: {answer['state']}" + (
                f": {answer['reason']}" if answer["reason"] else ""
            )
        else:
            written = client.results(args.job_id, args.out)
            answer = {"id": args.job_id, "files": [str(p) for p in written]}
            text = f"job {args.job_id}: {len(written)} files into {args.out}/"
    except LabClientError as exc:
        raise UsageError(str(exc)) from None
    print(json.dumps(answer) if args.json else text)
    return 0


def _place(answer: dict) -> str:
    """ ", 3 ahead of it (starts in about 4 min)" for a queued job; "" for any other."""
    if answer.get("position") is None:
        return ""
    eta_s = answer.get("eta_s")
    if eta_s is None:
        waiting = answer.get("waiting_for")
        return f", {answer['position']} ahead of it" + (f" (waiting: {waiting})" if waiting else "")
    when = f"{eta_s:.0f} s" if eta_s < 90 else f"{eta_s / 60:.0f} min"
    return f", {answer['position']} ahead of it (starts in about {when})"
