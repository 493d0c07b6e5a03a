"""The Gymnasium environment and its batched twin."""

from flutter_env.envs.flutter_suppression import FlutterSuppressionEnv

__all__ = ["FlutterSuppressionEnv"]
