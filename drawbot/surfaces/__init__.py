"""Drawable surfaces: triangle meshes and point clouds behind one query interface."""

from drawbot.surfaces.base import Projection, Surface
from drawbot.surfaces.cloud import PointCloudSurface
from drawbot.surfaces.mesh import MeshSurface
from drawbot.surfaces.reconstruct import ball_pivot, smooth_mesh

__all__ = ["MeshSurface", "PointCloudSurface", "Projection", "Surface", "ball_pivot",
           "smooth_mesh"]
