"""Small geometric value types shared by every layer."""

from drawbot.geometry.pose import Pose

__all__ = ["Pose"]
