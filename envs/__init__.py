"""Gymnasium environments on the twin.

``import envs`` registers ``microbot_arena/Navigate-v0``; without the import,
``gym.make("envs:microbot_arena/Navigate-v0")`` imports this module first
(gymnasium 1.x has no plugin entry points).
"""

from gymnasium.envs.registration import register, registry

from envs.navigate import NavigateEnv

ENV_ID = "microbot_arena/Navigate-v0"

if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="envs.navigate:NavigateEnv")

__all__ = ["ENV_ID", "NavigateEnv"]
