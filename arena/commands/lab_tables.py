"""``arena lab serve`` and ``arena lab worker``: a lab's queue, and the tables that take from it.

- ``serve``: the queue (:mod:`lab.server`), running each job on its backend in turn (or
  none itself: ``--workers-only``); without a users file it answers only on this machine.
- ``worker``: a table (or twin host) behind a server's queue, leasing its jobs
  (:mod:`lab.worker`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from arena.arguments import add_profile_argument, add_safety_argument, positive, whole
from arena.errors import UsageError
from arena.run_folders import output_folder

LOOPBACK = ("127.0.0.1", "localhost", "::1")


def configure_tables(actions: argparse._SubParsersAction) -> None:
    """``serve`` and ``worker``."""
    from arena.backends import add_backend_arguments

    serve = actions.add_parser(
        "serve",
        help="queue submitted programs: check each on the twin, then run it on the backend",
        description="queue submitted programs: check each on the twin, then run it on the backend, "
        "one at a time",
    )
    add_backend_arguments(serve)
    add_profile_argument(serve)
    add_safety_argument(serve)
    serve.add_argument("--host", default="127.0.0.1", help="address to serve on (others need --users)")
    serve.add_argument("--port", type=whole(1, 65535), default=8100)
    serve.add_argument(
        "--state", type=Path, default=Path("lab-state"), help="the queue and every job's files"
    )
    serve.add_argument("--users", type=Path, help="TOML: [users.NAME] token = '...' (admin = true)")
    serve.add_argument(
        "--job-limit", type=positive, default=1800.0, help="wall time a job may take, check and run [s]"
    )
    serve.add_argument(
        "--allow-weaker-sandbox",
        action="store_true",
        help="serve other users (--users) though this machine lacks part of the lab's sandbox",
    )
    serve.add_argument(
        "--max-queued", type=whole(1, 10_000), default=20, help="jobs a user (not an admin) may have queued"
    )
    serve.add_argument(
        "--submissions-per-minute",
        type=whole(1, 10_000),
        default=20,
        help="submissions a user (not an admin) may make in any 60 s",
    )
    serve.add_argument(
        "--table", help="the table the server's own runner serves (default: the backend's name)"
    )
    serve.add_argument(
        "--workers-only", action="store_true", help="run no job here: only workers (arena lab worker) do"
    )
    serve.add_argument(
        "--lease", type=positive, default=30.0, help="how long a worker's job waits for word from it [s]"
    )
    serve.set_defaults(handler=run_serve, seed=0)
    _configure_worker(actions)


def _configure_worker(actions: argparse._SubParsersAction) -> None:
    from arena.backends import add_backend_arguments

    worker = actions.add_parser(
        "worker",
        help="serve a lab server's queue from this table: lease its jobs, run them, send their results",
        description="serve a lab server's queue from this table (or twin host): lease the jobs of "
        "its table, run each (the check, then the run on this backend), send its results",
    )
    worker.add_argument("--server", required=True, help="the lab server's URL, http://HOST:PORT")
    worker.add_argument("--name", required=True, help="this worker's name (lower case, digits, - and _)")
    worker.add_argument("--table", help="the table it serves (default: the backend's name)")
    worker.add_argument("--token", help="a worker's token (worker = true in the server's users file)")
    add_backend_arguments(worker)
    add_profile_argument(worker)
    worker.add_argument(
        "--state", type=Path, default=Path("lab-worker"), help="the worker's folder (the job it runs)"
    )
    worker.add_argument("--poll", type=positive, default=1.0, help="wait between asks when no job waits [s]")
    worker.add_argument(
        "--allow-weaker-sandbox",
        action="store_true",
        help="serve a server with users (--token) though this machine lacks part of the lab's sandbox",
    )
    worker.set_defaults(handler=run_worker, seed=0)


def run_serve(args: argparse.Namespace) -> int:
    import uvicorn

    from arena.backends import backend_options
    from lab.queue import FairShare, JobQueue
    from lab.runner import JobRunner
    from lab.sandbox.probe import probe
    from lab.server import Users, create_app
    from lab.server_settings import ServerSettings
    from lab.worker_api import LeaseWatch, WorkerSettings

    options = backend_options(args)
    try:
        users = Users.load(args.users)
    except (OSError, ValueError) as exc:
        raise UsageError(f"--users: {exc}") from None
    if users.by_token is None and args.host not in LOOPBACK:
        raise UsageError(
            f"--host {args.host}: any address but this machine's needs --users FILE (a token each)"
        )
    weaker = probe().missing
    if users.by_token is not None and weaker and not args.allow_weaker_sandbox:
        raise UsageError(
            "this machine lacks part of the lab's sandbox: "
            + "; ".join(weaker)
            + ". Serving other users so needs --allow-weaker-sandbox"
        )
    state = output_folder(args.state, "--state")
    settings = ServerSettings(
        backend=args.backend,
        devices=dict(options.devices),
        profile=args.profile,
        safety=args.safety or "barriers",
        job_limit_s=args.job_limit,
    )
    settings.save(state)
    table = _table(args)
    queue = JobQueue(state / "lab.sqlite")
    for job in queue.recover(args.lease):
        print(f"job {job.id}: {job.state}: {job.reason}", flush=True)
    runner = None if args.workers_only else JobRunner(state, queue, settings, table=table)
    leases = LeaseWatch(queue, args.lease)
    leases.start()
    if runner is not None:
        runner.start()
    runs = "workers only" if runner is None else f"{args.backend} backend, table {table}"
    print(f"lab server on http://{args.host}:{args.port}/ ({runs}, state in {state})", flush=True)
    try:
        app = create_app(
            state,
            queue,
            users,
            profile=args.profile,
            job_limit_s=args.job_limit,
            share=FairShare(args.max_queued, args.submissions_per_minute),
            workers=WorkerSettings(settings.safety, args.job_limit, args.lease),
            table=None if runner is None else table,
        )
        uvicorn.run(app, host=args.host, port=args.port, log_level="warning")
    finally:
        if runner is not None:
            runner.stop()
        leases.stop()
    return 0


def _table(args: argparse.Namespace) -> str:
    from lab.job import table_name

    try:
        return table_name(args.table or args.backend, "--table")
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def run_worker(args: argparse.Namespace) -> int:
    import signal

    from arena.backends import backend_options
    from lab.job import table_name
    from lab.sandbox.probe import probe
    from lab.server_settings import ServerSettings
    from lab.worker import Worker, WorkerSpec

    options = backend_options(args)
    try:
        name = table_name(args.name, "--name")
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    weaker = probe().missing
    if args.token and weaker and not args.allow_weaker_sandbox:
        raise UsageError(
            "this machine lacks part of the lab's sandbox: "
            + "; ".join(weaker)
            + ". Serving a server with users (--token) so needs --allow-weaker-sandbox"
        )
    state = output_folder(args.state, "--state")
    spec = WorkerSpec(
        server=args.server,
        name=name,
        table=_table(args),
        backend=ServerSettings(
            backend=args.backend,
            devices=dict(options.devices),
            profile=args.profile,
        ),
        state=state,
        token=args.token,
        poll_s=args.poll,
    )
    worker = Worker(spec)
    for stop in (signal.SIGTERM, signal.SIGINT):  # its job stopped (the robots too) and queued again
        signal.signal(stop, lambda *_: worker.stopping.set())
    print(f"lab worker {name} (table {spec.table}, {args.backend} backend) for {args.server}", flush=True)
    worker.serve()
    return 0
