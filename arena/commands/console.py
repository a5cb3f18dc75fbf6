"""``arena console``: the operator's web console over the mission, on the twin or the table."""

from __future__ import annotations

import argparse
from pathlib import Path

from arena.arguments import add_plugin_arguments, add_profile_argument, port, seed
from arena.backends import add_backend_arguments, backend_options
from arena.errors import UsageError
from stack.config.paths import DEFAULT_SCENARIO

LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1")


def configure(console: argparse.ArgumentParser) -> None:
    console.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO, help="name or TOML file")
    add_profile_argument(console)
    add_plugin_arguments(console)
    add_backend_arguments(console)
    console.add_argument("--host", default="127.0.0.1", help="address to serve on (others need a token)")
    console.add_argument("--port", type=port, default=8000)
    console.add_argument("--token", help="required of every browser (generated when --host is not local)")
    console.add_argument(
        "--allow-origin",
        action="append",
        default=[],
        metavar="URL",
        help="another origin whose pages may drive the robots (the console's own always may)",
    )
    console.add_argument("--lab", metavar="URL", help="a lab server (arena lab serve) for the Lab panel")
    console.add_argument(
        "--lab-token", help="the console's token on that lab server (an admin's sees every job)"
    )
    console.add_argument(
        "--speed",
        type=_speed,
        default=1.0,
        help="twin: simulated seconds per wall second, or 'max' (default 1)",
    )
    console.add_argument("--seed", type=seed, default=0)
    console.add_argument("--out", type=Path, default=Path("runs"), help="folder for the run folders")
    console.set_defaults(handler=run_console)


def _speed(text: str) -> float | None:
    if text == "max":
        return None
    try:
        speed = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number or 'max', got {text!r}") from None
    from arena.console.messages import FASTEST, SLOWEST

    if not SLOWEST <= speed <= FASTEST:
        raise argparse.ArgumentTypeError(f"expected a speed from {SLOWEST} to {FASTEST:g}, got {text}")
    return speed


def run_console(args: argparse.Namespace) -> int:
    import secrets

    from arena.console.app import LOCAL_NAMES, create_app
    from arena.console.options import ConsoleOptions
    from arena.console.server import serve
    from stack.config import load_config

    load_config(
        args.scenario, profile=args.profile
    )  # a bad scenario or profile is one line now, not a page that says so
    backend = backend_options(args)
    token = args.token
    if token is None and args.host not in LOCAL_HOSTS:
        token = secrets.token_urlsafe(16)
    options = ConsoleOptions(
        scenario=args.scenario,
        profile=args.profile,
        backend=args.backend,
        backend_options=backend,
        speed=args.speed,
        out_root=args.out,
        controller=args.controller,
        safety=args.safety,
    )
    for origin in args.allow_origin:
        if not origin.startswith(("http://", "https://")) or origin.count("/") != 2:
            raise UsageError(
                f"--allow-origin {origin!r}: expected scheme://host[:port], as a browser sends it"
            )
    lab = None
    if args.lab is not None:
        from lab.client import LabClient

        if not args.lab.startswith(("http://", "https://")):
            raise UsageError(f"--lab {args.lab!r}: expected the lab server's URL, http://HOST:PORT")
        lab = LabClient(args.lab, args.lab_token, timeout_s=10.0)
    app = create_app(
        options,
        token=token,
        allowed_origins=tuple(args.allow_origin),
        allowed_hosts=LOCAL_NAMES if args.host in LOCAL_HOSTS else None,
        lab=lab,
    )
    host = f"[{args.host}]" if ":" in args.host else args.host
    print(f"console: http://{host}:{args.port}/" + (f"?token={token}" if token else ""), flush=True)
    return serve(app, args.host, args.port)
