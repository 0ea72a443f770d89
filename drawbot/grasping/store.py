"""The pre-annotated grasp set shipped with the package, and loading it for a pen."""

from __future__ import annotations

import json
import logging
from functools import lru_cache
from pathlib import Path

import numpy as np

from drawbot.config.scene import PenSpec
from drawbot.errors import ConfigError
from drawbot.geometry import Pose
from drawbot.grasping.annotate import DATA_FILE, annotate, pen_geometry, radius_at
from drawbot.grasping.grasp import Grasp

log = logging.getLogger(__name__)


def read_grasp_file(path: str | Path = DATA_FILE) -> tuple[dict[str, float], tuple[Grasp, ...]]:
    """(pen geometry, grasps) from an annotation file; ConfigError naming the file when unreadable."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
        grasps = tuple(Grasp(int(g["index"]), float(g["height_m"]), float(g["azimuth_rad"]), bool(g["flip"]),
                             Pose(g["position"], g["quaternion_xyzw"])) for g in data["grasps"])
        geometry = {k: float(v) for k, v in data["pen"].items()}
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigError(f"{path}: cannot read the grasp annotations: {exc}") from exc
    if [g.index for g in grasps] != list(range(len(grasps))):
        raise ConfigError(f"{path}: grasp indices must run 0..{len(grasps) - 1} in order")
    return geometry, grasps


@lru_cache(maxsize=16)
def pen_grasps(spec: PenSpec) -> tuple[Grasp, ...]:
    """The annotated grasps of ``spec``: the shipped file when it was made for this pen's
    geometry, else annotated now (same generator, a few tens of ms)."""
    geometry, grasps = read_grasp_file()
    mine = pen_geometry(spec)
    if all(np.isclose(mine[k], geometry.get(k, np.nan)) for k in mine):
        return grasps
    log.info("pen '%s' differs from the annotated pen: annotating its grasps", spec.name)
    return tuple(annotate(spec)[0])


def grasp_opening_m(spec: PenSpec, grasp: Grasp) -> float:
    """Per-finger opening [m] when the fingers close on the pen at this grasp."""
    return radius_at(spec, grasp.height_m)
