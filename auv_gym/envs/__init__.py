"""Gymnasium environments of auv-gym."""

from auv_gym.envs.tracking import TrackingEnv

__all__ = ["TrackingEnv"]
