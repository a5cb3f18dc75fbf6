"""Keys that moved when the parts took their settings (0.3, 0.4): an old config file fails with
one line saying where its key went, naming the file that set it, rather than "unknown key".

Each entry is an old dotted key (a table or a key) and its new place; ``<planner>`` stands
for the planner the config chooses (``planner.planner``), whose table holds its settings.
"""

from __future__ import annotations

from typing import Any

from stack.config.parts import PlannerConfig

MOVED: dict[str, str] = {
    "planner.radius_m": "[planner.<planner>] as radius_m (each planner's own table)",
    "planner.shrinking_radius": "[planner.<planner>] as shrinking_radius (each planner's own table)",
    "physics": "[backend.twin.physics]",
    "effects": "[backend.twin.effects]",
    "look": "[backend.twin.look]",
    "faults": "[backend.twin.faults]",
    "radio.addresses": "[backend.hardware.xbee.addresses]",
    "radio.api_mode": "[backend.hardware.xbee] as api_mode",
    "radio.baud": "[backend.hardware.xbee] as baud",
    "radio.status_timeout_s": "[backend.hardware.xbee] as status_timeout_s",
    "robot.firmware": "[backend.hardware.firmware]",
    "robot.mass_kg": "[backend.twin.robot] as mass_kg (the twin's build)",
    "robot.traction_force_n": "[backend.twin.robot] as traction_force_n (the twin's build)",
    "robot.wheel_radius_spread": "[backend.twin.robot] as wheel_radius_spread (the twin's build)",
    "robot.motor_gain_spread": "[backend.twin.robot] as motor_gain_spread (the twin's build)",
    "safety.min_gap_m": "[safety.circle_rules] as min_gap_m (the circle rules' own table)",
    "timing.predict_poses": 'timing.pose_prediction ("now" where it was true, "none" where false)',
    "safety.replan_after_s": "[safety.circle_rules] as replan_after_s (the circle rules' own table)",
}


def moved_keys(tree: dict[str, Any]) -> list[tuple[str, str]]:
    """(old dotted key, one line saying where it went) for each old key ``tree`` (a config
    as TOML gives it) still uses, in :data:`MOVED`'s order."""
    table = tree.get("planner")
    planner = table.get("planner") if isinstance(table, dict) else None
    planner = planner or PlannerConfig.model_fields["planner"].default
    found = []
    for old, new in MOVED.items():
        node: Any = tree
        for part in old.split("."):
            node = node.get(part) if isinstance(node, dict) else None
        if node is not None:
            where = new.replace("<planner>", str(planner))
            found.append((old, f"moved to {where}"))
    return found
