"""Calibrating a camera: the printable board (:mod:`arena.calibration.sheet`)."""
