"""Errors of the runtime that the CLI reports as one line (no heavy imports here)."""


class SurveyFailed(RuntimeError):
    """The camera never showed a calibrated table with every robot; the message says what was missing."""
