"""The real table as a backend: the overhead camera, the XBee coordinator, the host's clock."""

from __future__ import annotations

from hardware.settings import hardware_settings
from stack.config.schema import ArenaConfig
from stack.runtime.backend import Backend, BackendOptions, BackendUnavailable


def open_hardware(config: ArenaConfig, options: BackendOptions) -> Backend:
    """Open the camera at ``options.devices["camera_source"]`` and the coordinator on
    ``options.devices["serial_port"]`` (its arguments ``--camera`` and ``--serial``).

    Raises :class:`BackendUnavailable`, naming the device and why, when either is
    missing or cannot be opened (and closes what was opened)."""
    from hardware.camera import CameraError, OpenCVCamera
    from hardware.clock import RealClock
    from hardware.xbee_radio import RadioError, XBeeRadio

    serial_port, camera_source = options.devices.get("serial_port"), options.devices.get("camera_source")
    if not serial_port or camera_source is None:
        raise BackendUnavailable("--backend hardware needs --serial PORT and --camera SOURCE")
    try:
        camera = OpenCVCamera(camera_source, config.camera, latency_s=config.timing.pose_latency_s)
    except CameraError as exc:
        raise BackendUnavailable(str(exc)) from None
    try:
        radio = XBeeRadio(serial_port, config.radio, hardware_settings(config).xbee)
    except RadioError as exc:
        camera.close()
        raise BackendUnavailable(str(exc)) from None
    return Backend(
        name="hardware", camera=camera, radio=radio, clock=RealClock(), closers=[radio.close, camera.close]
    )
