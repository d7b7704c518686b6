"""Gymnasium environments of auv-gym."""

from auv_gym.envs.tracking import TrackingEnv
from auv_gym.envs.vector import TrackingVectorEnv

__all__ = ["TrackingEnv", "TrackingVectorEnv"]
