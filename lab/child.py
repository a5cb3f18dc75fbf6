"""The process a lab program runs in: ``python -m lab.child FD PROGRAM SCRATCH SETTINGS``
(SETTINGS: JSON of its limits, whether it is in the sandbox, the user to become if root).

In its sandbox (:mod:`lab.sandbox`), it confines itself (:mod:`lab.confinement`), imports
the program (or loads an ONNX policy, :mod:`lab.policy`), and then answers the lab's JSON
lines on the socket it inherited as ``FD``: ``{"setup": info}`` and ``{"step": obs}``, one
reply each. A reply is ``{"ok": ...}``, or ``{"error": ...}`` with
the program's traceback (its own frames only), or ``{"malformed": ...}`` naming what was
wrong with what ``step`` returned. The lab trusts none of it: it checks every reply again
(:mod:`lab.commands`).
"""

from __future__ import annotations

import importlib.util
import json
import os
import socket
import sys
import traceback
from dataclasses import replace
from pathlib import Path
from typing import Any

from lab.confinement import Limits, confine
from lab.contract import Info, Observation

_OWN = str(Path(__file__).parent)


def _traceback(exc: BaseException) -> str:
    """The exception as Python prints it, without the frames of this module."""
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if not f.filename.startswith(_OWN)]
    lines = ["Traceback (most recent call last):\n", *traceback.format_list(frames)]
    return "".join(lines + traceback.format_exception_only(type(exc), exc))


def _plain(value: Any) -> Any:
    """numpy's scalars and arrays as JSON has them; anything else is refused (TypeError)."""
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not a number")


def encode(result: Any) -> str:
    """What ``step`` returned, as a reply line: the (id, command) pairs as they came, keys
    and all (JSON would make an int key a string), or what was malformed about it."""
    if not isinstance(result, dict):
        return json.dumps(
            {"malformed": f"step returned {type(result).__name__}, not a dict of robot id -> (v, w)"}
        )
    try:
        return json.dumps({"ok": [[key, value] for key, value in result.items()]}, default=_plain)
    except (TypeError, ValueError) as exc:
        return json.dumps({"malformed": f"step returned something that is not numbers: {exc}"})


def _load(path: Path) -> Any:
    """The program: a Python file's module, or the lab's runner of an ONNX policy."""
    if path.suffix == ".onnx":
        from lab.policy import OnnxPolicy

        return OnnxPolicy.load(path)
    spec = importlib.util.spec_from_file_location("program", path)
    if spec is None or spec.loader is None:
        raise ImportError(f"{path} is not a Python file")
    module = importlib.util.module_from_spec(spec)
    sys.modules["program"] = module
    spec.loader.exec_module(module)
    return module


def _send(channel: Any, line: str) -> None:
    channel.write(line.encode() + b"\n")
    channel.flush()


def serve(channel: Any, program: Any, limits: Limits | None = None) -> None:
    """Answer the lab's requests until it closes the socket; ``setup`` is told ``limits``."""
    setup, step = getattr(program, "setup", None), program.step
    last: Observation | None = None
    for line in channel:
        request = json.loads(line)
        try:
            if "setup" in request:
                if callable(setup):
                    setup(replace(Info.from_json(request["setup"]), limits=limits))
                reply = json.dumps({"ok": None})
            else:
                last = Observation.from_json(request["step"], last)
                reply = encode(step(last))
        except BaseException as exc:  # the program's, whatever it is: reported, then the end
            _send(channel, json.dumps({"error": _traceback(exc)}))
            return
        _send(channel, reply)


def main(argv: list[str]) -> int:
    fd, program, scratch, settings = int(argv[0]), Path(argv[1]), Path(argv[2]), json.loads(argv[3])
    channel = socket.socket(fileno=fd).makefile("rwb")
    os.chdir(scratch)
    limits = Limits(**settings["limits"])
    unconfined = confine(
        limits,
        program.parent,
        scratch,
        sandboxed=settings["sandboxed"],
        uid=settings["uid"],
    )
    try:
        module = _load(program)
        if not callable(getattr(module, "step", None)):
            raise AttributeError(f"{program.name} has no step(obs) function")
    except BaseException as exc:
        _send(channel, json.dumps({"error": _traceback(exc)}))
        return 1
    _send(channel, json.dumps({"ready": {"unconfined": unconfined}}))
    serve(channel, module, limits)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
