"""The hello: the whole picture a page needs when it connects, and again whenever it changes
(a mission opened or ended, the table surveyed again).

The scenarios it may switch to, the planners, every reason a robot may be held for (each
with its colour: the page knows none by name), the table and its calibration, the mission's
map, routes and tracks so far (:class:`arena.console.outbound.Hello`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from arena.console.outbound import Hello, HoldKind

if TYPE_CHECKING:
    from arena.console.options import ConsoleOptions
    from stack.config.schema import ArenaConfig
    from stack.runtime.loop import Pacing
    from stack.runtime.mission import Mission


def hold_kinds() -> list[HoldKind]:
    """Every reason of every registered safety filter (:func:`stack.safety.registry.hold_reasons`)."""
    from stack.safety.registry import hold_reasons

    return [HoldKind.model_validate(reason.as_json()) for reason in hold_reasons()]


def hello(
    options: ConsoleOptions,
    *,
    scenario: str,
    config: ArenaConfig | None,
    mission: Mission | None,
    plots: list[int],
    error: str,
    pacing: Pacing,
    lab: bool,
) -> dict[str, Any]:
    """The hello for the console's state now: ``scenario`` the one open (or to open),
    ``config`` and ``mission`` None where there is none, ``plots`` the robots plotted."""
    from stack.config import SCENARIO_DIR
    from stack.planning.registry import PLANNERS

    name = config.scenario.name if config is not None else scenario
    message = Hello(
        backend=options.backend,
        scenario=name,
        scenarios=sorted(
            {p.stem for p in SCENARIO_DIR.glob("*.toml")} | ({name} if config is not None else set())
        ),
        planners=list(PLANNERS.names()),
        hold_reasons=hold_kinds(),
        error=error,
        paused=pacing.paused,
        speed=pacing.speed,
        lab=lab,
    )
    if config is not None:
        message.describe_table(config, mission, options.frame_width_px)
    if mission is not None:
        message.describe_mission(mission, plots)
    return message.json_dict()
