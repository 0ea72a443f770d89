"""Perception: point clouds, segmentation, templates, registration and in-hand correction.

Modules: :mod:`~drawbot.perception.cloud` (the camera's point cloud),
:mod:`~drawbot.perception.segment` (plane removal, DBSCAN),
:mod:`~drawbot.perception.templates` (viewpoint-aware templates, eq. 1),
:mod:`~drawbot.perception.register` (hypotheses, ICP, fitness, roll observability),
:mod:`~drawbot.perception.pens` (pen registration around a prior),
:mod:`~drawbot.perception.rack` (pens in a known rack),
:mod:`~drawbot.perception.target` (the drawing target),
:mod:`~drawbot.perception.inhand` (the held pen and eq. 2),
:mod:`~drawbot.perception.calibrate` (the camera's pose from the robot's own links).
Only ``cloud`` is imported here; the others load Open3D when used.
"""

from drawbot.perception.cloud import PointCloud

__all__ = ["PointCloud"]
