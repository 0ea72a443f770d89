"""Drawable surfaces: triangle meshes and point clouds behind one query interface."""

from drawbot.surfaces.base import Projection, Surface
from drawbot.surfaces.cloud import PointCloudSurface, ball_pivot
from drawbot.surfaces.mesh import MeshSurface

__all__ = ["MeshSurface", "PointCloudSurface", "Projection", "Surface", "ball_pivot"]
