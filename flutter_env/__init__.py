"""flutter_env: active flutter suppression by optimal control, and a Gymnasium benchmark.

Importing the package registers ``FlutterSuppression-v0``.
"""

from gymnasium.envs.registration import register, registry

from flutter_env.config import MAX_EPISODE_STEPS

ENV_ID = "FlutterSuppression-v0"

if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="flutter_env.envs.flutter_suppression:FlutterSuppressionEnv",
             vector_entry_point="flutter_env.envs.vector:_vector_entry_point", max_episode_steps=MAX_EPISODE_STEPS)

__all__ = ["ENV_ID"]
