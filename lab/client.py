"""``arena lab submit | status | results``: the lab server's API from the command line (the
standard library's HTTP, no more is needed)."""

from __future__ import annotations

import base64
import io
import json
import tarfile
import urllib.error
import urllib.request
from pathlib import Path, PurePosixPath
from typing import Any


class LabClientError(Exception):
    """The server refused (its message, ``status`` its HTTP status), or could not be reached
    (``status`` None)."""

    def __init__(self, message: str, status: int | None = None) -> None:
        super().__init__(message)
        self.status = status


class LabClient:
    def __init__(self, server: str, token: str | None = None, timeout_s: float = 60.0) -> None:
        self.server = server.rstrip("/")
        self.token = token
        self.timeout_s = timeout_s

    def _call(self, method: str, path: str, body: dict[str, Any] | None = None) -> bytes:
        data = None if body is None else json.dumps(body).encode()
        request = urllib.request.Request(self.server + path, data=data, method=method)
        request.add_header("Content-Type", "application/json")
        if self.token:
            request.add_header("Authorization", f"Bearer {self.token}")
        try:
            with urllib.request.urlopen(request, timeout=self.timeout_s) as response:
                return bytes(response.read())
        except urllib.error.HTTPError as exc:
            try:
                message = json.loads(exc.read())["error"]
            except (ValueError, KeyError, TypeError):
                message = exc.reason
            raise LabClientError(f"{self.server}: {exc.code}: {message}", exc.code) from None
        except (urllib.error.URLError, OSError) as exc:
            reason = getattr(exc, "reason", exc)
            raise LabClientError(f"no lab server at {self.server} ({reason})") from None

    def submit(self, program: Path, scenario: str, options: dict[str, Any] | None = None) -> dict[str, Any]:
        """A Python program, or an ONNX policy with its manifest beside it."""
        body = {"program_name": program.name, "scenario": scenario, "options": options or {}}
        if program.suffix == ".onnx":
            from lab.policy import manifest_path

            manifest = manifest_path(program)
            if not manifest.is_file():
                raise LabClientError(
                    f"no manifest {manifest.name} beside {program.name} (it names the environment)"
                )
            body["program"] = base64.b64encode(program.read_bytes()).decode()
            body["manifest"] = manifest.read_text()
        else:
            body["program"] = program.read_text()
        return dict(json.loads(self._call("POST", "/api/jobs", body)))

    def status(self, job_id: str) -> dict[str, Any]:
        return dict(json.loads(self._call("GET", f"/api/jobs/{job_id}")))

    def jobs(self) -> list[dict[str, Any]]:
        return list(json.loads(self._call("GET", "/api/jobs"))["jobs"])

    def cancel(self, job_id: str) -> dict[str, Any]:
        return dict(json.loads(self._call("POST", f"/api/jobs/{job_id}/cancel")))

    def live(self, job_id: str) -> dict[str, Any]:
        """The running job's robots as its live view last wrote them."""
        return dict(json.loads(self._call("GET", f"/api/jobs/{job_id}/live")))

    def live_frame(self, job_id: str) -> bytes:
        """The running job's newest camera frame (JPEG)."""
        return self._call("GET", f"/api/jobs/{job_id}/live.jpg")

    def archive(self, job_id: str) -> bytes:
        """The ended job's folder as a .tar.gz."""
        return self._call("GET", f"/api/jobs/{job_id}/results")

    def results(self, job_id: str, out: Path) -> list[Path]:
        """The job's files into ``out``; returns them. Only plain files with paths inside
        ``out`` are taken from the archive."""
        archive = self.archive(job_id)
        written = []
        with tarfile.open(fileobj=io.BytesIO(archive), mode="r:gz") as tar:
            for member in tar.getmembers():
                name = PurePosixPath(member.name)
                if not member.isfile() or name.is_absolute() or ".." in name.parts:
                    continue
                target = out.joinpath(*name.parts)
                target.parent.mkdir(parents=True, exist_ok=True)
                source = tar.extractfile(member)
                if source is not None:
                    target.write_bytes(source.read())
                    written.append(target)
        return written
