"""The settings of RRT*'s rewiring, the tables ``[planner.rrtstar]`` and ``[planner.informed]``:
a module of their own, so that checking a config imports none of the compiled tree
(:mod:`stack.planning.rrtstar` grows it)."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from stack.config.schema import PluginSettings


class RewiringSettings(PluginSettings):
    """RRT*'s rewiring (the tables ``[planner.rrtstar]`` and ``[planner.informed]``)."""

    radius_m: Annotated[float, Field(gt=0, le=2)] = 0.20
    """R: rewiring radius [m] (unless shrinking_radius)."""
    shrinking_radius: bool = False
    """Use Karaman and Frazzoli's radius min(gamma sqrt(log n / n), epsilon) instead of R."""
