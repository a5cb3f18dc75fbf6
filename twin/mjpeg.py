"""The twin's camera as an MJPEG stream over HTTP, as a network camera serves it.

``MjpegServer`` serves ``/stream.mjpg`` (multipart/x-mixed-replace, one JPEG
per part) on 127.0.0.1; OpenCV's capture opens the URL like a real camera.
Frames are handed to it with :meth:`publish`; every client gets the newest.
"""

from __future__ import annotations

import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import cv2
import numpy as np

BOUNDARY = b"frame"


class MjpegServer:
    def __init__(self, port: int = 0, host: str = "127.0.0.1", jpeg_quality: int = 90) -> None:
        self._jpeg_quality = jpeg_quality
        self._condition = threading.Condition()
        self._jpeg: bytes | None = None
        self._sequence = 0
        self._stopped = False
        server = self

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:  # noqa: N802 (the http.server interface)
                if self.path != "/stream.mjpg":
                    self.send_error(404, "only /stream.mjpg is served")
                    return
                self.send_response(200)
                self.send_header("Content-Type", f"multipart/x-mixed-replace; boundary={BOUNDARY.decode()}")
                self.send_header("Cache-Control", "no-cache")
                self.end_headers()
                seen = -1
                try:
                    while True:
                        jpeg, seen = server._wait(seen)
                        if jpeg is None:
                            return
                        self.wfile.write(
                            b"--"
                            + BOUNDARY
                            + b"\r\nContent-Type: image/jpeg\r\n"
                            + f"Content-Length: {len(jpeg)}\r\n\r\n".encode()
                            + jpeg
                            + b"\r\n"
                        )
                except (BrokenPipeError, ConnectionResetError):
                    return

            def log_message(self, format: str, *args) -> None:  # noqa: A002
                return

        self._http = ThreadingHTTPServer((host, port), Handler)
        self._http.daemon_threads = True
        self._thread = threading.Thread(target=self._http.serve_forever, name="mjpeg", daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        host, port = self._http.server_address[:2]
        assert isinstance(host, str), "an IPv4 or IPv6 server has a textual address"
        return f"http://{host}:{port}/stream.mjpg"

    def publish(self, image: np.ndarray) -> None:
        ok, encoded = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, self._jpeg_quality])
        if not ok:
            raise ValueError("the frame could not be JPEG-encoded")
        with self._condition:
            self._jpeg = encoded.tobytes()
            self._sequence += 1
            self._condition.notify_all()

    def _wait(self, seen: int, timeout_s: float = 5.0) -> tuple[bytes | None, int]:
        with self._condition:
            self._condition.wait_for(
                lambda: self._stopped or (self._jpeg is not None and self._sequence != seen),
                timeout=timeout_s,
            )
            if self._stopped or self._jpeg is None:
                return None, seen
            return self._jpeg, self._sequence

    def close(self) -> None:
        with self._condition:
            self._stopped = True
            self._condition.notify_all()
        self._http.shutdown()
        self._http.server_close()
