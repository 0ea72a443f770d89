"""Perception: point clouds, segmentation, registration and in-hand correction."""

from drawbot.perception.cloud import PointCloud

__all__ = ["PointCloud"]
