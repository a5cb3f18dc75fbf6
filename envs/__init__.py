"""Gymnasium environments on the twin.

``import envs`` registers ``microbot_arena/Navigate-v0`` and ``microbot_arena/FleetNavigate-v0``
(a vector environment only: ``gym.make_vec(..., vectorization_mode="vector_entry_point")``,
:mod:`envs.fleet.vector`); without the import,
``gym.make("envs:microbot_arena/Navigate-v0")`` imports this module first
(gymnasium 1.x has no plugin entry points). The environments' modules are imported when
first used: a lab policy's process needs only :mod:`envs.observation`.
"""

from typing import Any

from gymnasium.envs.registration import register, registry

ENV_ID = "microbot_arena/Navigate-v0"

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="envs.navigate:NavigateEnv",
        vector_entry_point="envs.navigate_vector:NavigateVectorEnv",
    )

FLEET_ENV_ID = "microbot_arena/FleetNavigate-v0"

if FLEET_ENV_ID not in registry:
    register(id=FLEET_ENV_ID, vector_entry_point="envs.fleet.vector:FleetNavigateVectorEnv")

__all__ = ["ENV_ID", "FLEET_ENV_ID", "NavigateEnv", "NavigateVectorEnv"]


def __getattr__(name: str) -> Any:
    if name == "NavigateEnv":
        from envs.navigate import NavigateEnv

        return NavigateEnv
    if name == "NavigateVectorEnv":
        from envs.navigate_vector import NavigateVectorEnv

        return NavigateVectorEnv
    raise AttributeError(f"module 'envs' has no attribute {name!r}")
