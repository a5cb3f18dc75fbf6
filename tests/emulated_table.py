"""The emulated table (``arena hardware emulate``: the coordinator on a pseudo-terminal, the
camera as an MJPEG stream, the twin in real time) for tests that drive the hardware path."""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path
from typing import Any


def run_smoke_mission(table: Any, out: Path, duration_s: float) -> tuple[int, dict[str, Any]]:
    """``arena run hardware_smoke --backend hardware`` against a running emulated table (its
    ``link`` and ``url``): the exit status, and the summary the run wrote to ``out``."""
    import json

    from arena.cli import main

    argv = ["run", "hardware_smoke", "--backend", "hardware", "--serial", str(table.link)]
    argv += ["--camera", table.url, "--out", str(out), "--no-progress", "--rerun", "off"]
    code = main([*argv, "--duration", str(duration_s)])
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").is_file() else {}
    return code, summary


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class EmulatedTable:
    """The emulated table for a test: in this process (its parts reachable: the
    coordinator, the stream, the physics), or as ``arena hardware emulate`` in a process of
    its own, as the real devices are (what it printed once stopped: its watchdog stops)."""

    def __init__(self, folder: Path, own_process: bool) -> None:
        from stack.config import load_config

        self.config = load_config("hardware_smoke")
        self.link = folder / "xbee"
        self.own_process = own_process
        self.camera_port = free_port()
        self.url = f"http://127.0.0.1:{self.camera_port}/stream.mjpg"
        self.process: subprocess.Popen | None = None
        self.table = None
        self.start()

    def start(self) -> None:
        from emulation.table import RealTimeTwin

        if not self.own_process:
            self.table = RealTimeTwin(self.config, self.link, camera_port=self.camera_port)
            return
        argv = ["hardware", "emulate", "hardware_smoke", "--link", str(self.link)]
        argv += ["--camera-port", str(self.camera_port)]
        self.process = subprocess.Popen(
            [sys.executable, "-m", "arena.cli", *argv], stdout=subprocess.PIPE, text=True
        )
        assert self.process.stdout is not None
        for line in self.process.stdout:  # ready once it says where its camera is
            if line.startswith("camera:"):
                return
        raise AssertionError("the emulated table did not start")

    def kill(self) -> None:
        """Unplug everything at once: the process is killed (no goodbye on the line), and its
        link goes as an unplugged device's node does (left behind, it could point at a
        terminal another test's emulator has since been given, which a new emulator rightly
        refuses to take over)."""
        assert self.process is not None
        self.process.kill()
        self.process.wait(30)
        self.link.unlink(missing_ok=True)

    def stop(self) -> str:
        """End it; what it printed as it stopped."""
        if self.table is not None:
            self.table.close()
            self.table = None
            return ""
        if self.process is None or self.process.poll() is not None:
            return ""
        self.process.terminate()
        out, _ = self.process.communicate(timeout=30)
        return out
