"""Viewpoint-aware templates: the model's surface as a depth camera would sample it.

The paper's uneven sampling (its eq. 1): a face whose normal makes the angle
θ with the direction from the model's geometric centre to the camera gets the
density ρ(θ) = 1 / (1 + exp(θ − π/2)) − 0.5 — faces turned to the camera are
dense, side faces sparse, back faces (θ ≥ π/2, ρ ≤ 0) dropped. The even
template, kept for comparison, samples the same front faces uniformly.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from drawbot.geometry.pose import Pose
from drawbot.pen_model import TriangleMesh

TemplateMode = Literal["uneven", "even"]
TEMPLATE_MODES: tuple[TemplateMode, ...] = ("uneven", "even")


def uneven_density(theta_rad: npt.ArrayLike) -> np.ndarray:
    """ρ(θ) of the paper's eq. 1, clipped at 0 (back faces get none); θ [rad], any shape."""
    theta = np.asarray(theta_rad, dtype=float)
    return np.maximum(1.0 / (1.0 + np.exp(theta - 0.5 * np.pi)) - 0.5, 0.0)


def face_view_angles(mesh: TriangleMesh, eye_obj: npt.ArrayLike) -> np.ndarray:
    """θ (M,) [rad]: each face normal against the direction from the mesh's centre to the eye.

    ``eye_obj`` (3,) [m] is the camera position in the mesh frame. An open mesh (a shell, a
    scan) is seen from both sides: a face's θ is that of its side turned to the eye (≤ π/2).
    """
    eye = np.asarray(eye_obj, dtype=float).reshape(3)
    lo, hi = mesh.bounds
    view = eye - 0.5 * (lo + hi)
    view /= max(float(np.linalg.norm(view)), 1e-12)
    cos = np.clip(mesh.face_normals @ view, -1.0, 1.0)
    return np.arccos(cos if mesh.is_closed else np.abs(cos))


@dataclass(frozen=True, eq=False)
class Template:
    """Template points (N, 3) [m] and unit normals (N, 3), in the model frame."""

    points: np.ndarray
    normals: np.ndarray
    mode: TemplateMode

    def __len__(self) -> int:
        return len(self.points)


def view_template(
    mesh: TriangleMesh,
    T_world_obj: Pose,
    eye_world: npt.ArrayLike,
    n: int,
    rng: np.random.Generator,
    mode: TemplateMode = "uneven",
    visible: Callable[[np.ndarray], np.ndarray] | None = None,
) -> Template:
    """A partial-view template of ``mesh`` posed at ``T_world_obj`` seen from ``eye_world``.

    ``n`` points are drawn over the front faces, with probability ∝ area × ρ(θ)
    (``"uneven"``) or ∝ area (``"even"``), drawn from ``rng`` (a registration's, seeded
    by its config from the run's seed). ``visible`` optionally maps world
    points (K, 3) to a keep-mask (K,) — e.g. what a rack's sleeve hides — and
    is applied after sampling, so the template may have fewer than ``n`` points.
    """
    if mode not in TEMPLATE_MODES:
        raise ValueError(f"template mode must be one of {TEMPLATE_MODES}, got {mode!r}")
    if n < 1:
        raise ValueError(f"n must be positive, got {n}")
    eye_obj = T_world_obj.inverse().apply(np.asarray(eye_world, dtype=float).reshape(3))
    theta = face_view_angles(mesh, eye_obj)
    areas = mesh.face_areas
    front = theta < 0.5 * np.pi
    weight = areas * (uneven_density(theta) if mode == "uneven" else front.astype(float))
    if weight.sum() <= 0:
        raise ValueError("no face of the mesh faces the camera")
    idx = rng.choice(len(weight), size=n, p=weight / weight.sum())
    tri = mesh.vertices[mesh.faces[idx]]
    r1 = np.sqrt(rng.random(n))[:, None]
    r2 = rng.random(n)[:, None]
    pts = (1 - r1) * tri[:, 0] + r1 * (1 - r2) * tri[:, 1] + r1 * r2 * tri[:, 2]
    normals = mesh.face_normals[idx]
    if not mesh.is_closed:  # an open mesh's normals on the side turned to the eye
        lo, hi = mesh.bounds
        normals = normals * np.where(normals @ (eye_obj - 0.5 * (lo + hi)) < 0.0, -1.0, 1.0)[:, None]
    if visible is not None:
        keep = np.asarray(visible(T_world_obj.apply(pts)), dtype=bool)
        pts, normals = pts[keep], normals[keep]
    return Template(pts, normals, mode)
