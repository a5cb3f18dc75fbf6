"""The runs layer: one way to open a run (:mod:`run.opening`), below every way in."""
