"""A worker's results go to the server streamed from the disk, never whole in memory (a
job's results may be a GiB)."""

from __future__ import annotations

import hashlib
import json
import threading
import tracemalloc
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

from lab.client import LabClient

SIZE = 24 << 20


class Receiver(BaseHTTPRequestHandler):
    def do_POST(self) -> None:  # noqa: N802 (http.server's name)
        left, digest = int(self.headers["Content-Length"]), hashlib.sha256()
        while left:
            chunk = self.rfile.read(min(left, 1 << 16))
            digest.update(chunk)
            left -= len(chunk)
        answer = json.dumps({"sha256": digest.hexdigest()}).encode()
        self.send_response(200)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(answer)))
        self.end_headers()
        self.wfile.write(answer)

    def log_message(self, *args: object) -> None:
        pass


def test_a_file_is_posted_in_pieces_and_arrives_whole(tmp_path):
    archive = tmp_path / "results.tar.gz"
    with archive.open("wb") as out:
        for k in range(SIZE >> 20):
            out.write(hashlib.sha256(bytes([k])).digest() * (1 << 15))
    server = ThreadingHTTPServer(("127.0.0.1", 0), Receiver)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        client = LabClient(f"http://127.0.0.1:{server.server_port}")
        tracemalloc.start()
        answer = client.post_file("/api/worker/jobs/x/archive", archive, "application/gzip")
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    finally:
        server.shutdown()
        thread.join()
    assert answer["sha256"] == hashlib.sha256(archive.read_bytes()).hexdigest()
    assert peak < SIZE // 8, f"{peak:,} bytes at the peak for a {SIZE:,}-byte file"
