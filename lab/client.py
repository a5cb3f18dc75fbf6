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
from typing import Any, BinaryIO

from lab.sizes import MAX_MANIFEST_BYTES, MAX_PROGRAM_BYTES, MAX_SCENARIO_BYTES, too_big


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

    def _call(
        self,
        method: str,
        path: str,
        body: dict[str, Any] | None = None,
        *,
        raw: bytes | BinaryIO | None = None,
        size: int | None = None,
        kind: str = "application/json",
    ) -> bytes:
        """``method`` on ``path`` with ``body`` as JSON (or ``raw`` of ``kind``: bytes, or an
        open file of ``size`` bytes, streamed); the answer's bytes."""
        data = raw if raw is not None else None if body is None else json.dumps(body).encode()
        size = len(data) if isinstance(data, bytes) else size or 0
        request = urllib.request.Request(self.server + path, data=data, method=method)
        request.add_header("Content-Type", kind)
        if data is not None:
            request.add_header("Content-Length", str(size))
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
            if isinstance(reason, BrokenPipeError | ConnectionResetError) and size >= 1 << 16:
                raise LabClientError(
                    f"{self.server} closed the connection while a submission of {size:,} "
                    "bytes was sent: it may be over the server's limits (docs/lab.md, Sizes)"
                ) from None
            raise LabClientError(f"no lab server at {self.server} ({reason})") from None

    def submit(self, program: Path, scenario: str, options: dict[str, Any] | None = None) -> dict[str, Any]:
        """A Python program, or an ONNX policy with its manifest beside it; ``scenario`` a
        shipped scenario's name, or a TOML file of this machine (:func:`scenario_fields`).
        Files over the server's sizes (:mod:`lab.sizes`) are refused here, unsent."""
        body: dict[str, Any] = {"program_name": program.name, **scenario_fields(scenario)}
        body["options"] = options or {}
        code = program.read_bytes()
        if len(code) > MAX_PROGRAM_BYTES:
            raise LabClientError(too_big(program.name, len(code), MAX_PROGRAM_BYTES))
        if program.suffix == ".onnx":
            from lab.policy import manifest_path

            manifest = manifest_path(program)
            if not manifest.is_file():
                raise LabClientError(
                    f"no manifest {manifest.name} beside {program.name} (it names the environment)"
                )
            if manifest.stat().st_size > MAX_MANIFEST_BYTES:
                raise LabClientError(too_big(manifest.name, manifest.stat().st_size, MAX_MANIFEST_BYTES))
            body["program"] = base64.b64encode(code).decode()
            body["manifest"] = manifest.read_text()
        else:
            body["program"] = code.decode("utf-8", errors="replace")
        return dict(json.loads(self._call("POST", "/api/jobs", body)))

    def post(self, path: str, body: dict[str, Any]) -> dict[str, Any]:
        """``body`` as JSON to ``path``; the JSON answer (a worker's calls, :mod:`lab.worker`)."""
        return dict(json.loads(self._call("POST", path, body)))

    def post_file(self, path: str, file: Path, kind: str) -> dict[str, Any]:
        """The file to ``path``, streamed from the disk (a job's results may be a GiB)."""
        with file.open("rb") as handle:
            return dict(json.loads(self._call("POST", path, raw=handle, size=file.stat().st_size, kind=kind)))

    def workers(self) -> list[dict[str, Any]]:
        return list(json.loads(self._call("GET", "/api/workers"))["workers"])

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


def scenario_fields(scenario: str) -> dict[str, str]:
    """A submission's scenario: ``{"scenario": NAME}`` for a shipped one's name, or
    ``{"scenario_toml": TEXT}`` for a file of this machine (a path, or a name ending in
    ``.toml``). The server takes a file's ``[scenario]`` table alone and follows no
    include: a file whose ``[scenario]`` comes in part from what it includes is refused
    here, saying so."""
    path = Path(scenario)
    if not (path.suffix == ".toml" or path.parent != Path(".") or path.is_file()):
        return {"scenario": scenario}
    if not path.is_file():
        raise LabClientError(f"{scenario}: no such scenario file")
    size = path.stat().st_size
    if size > MAX_SCENARIO_BYTES:
        raise LabClientError(too_big(path.name, size, MAX_SCENARIO_BYTES))
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise LabClientError(f"{scenario}: cannot read it as a scenario ({exc})") from None
    import tomllib

    from stack.config.loader import ConfigError, load_tree

    try:
        own = tomllib.loads(text).get("scenario")
        merged = load_tree(path).get("scenario")
    except (tomllib.TOMLDecodeError, ConfigError) as exc:
        raise LabClientError(f"{scenario}: {exc}") from None
    if own != merged:
        raise LabClientError(
            f"{path.name}: part of its [scenario] comes from a file it includes; a lab server "
            "follows no include: put the whole [scenario] table in the file"
        )
    return {"scenario_toml": text}
