"""Annotate the grasps of a pen: positions along the barrel × palm directions × finger orientations.

Each candidate closes the fingers on the pen at ``height_m`` above the tip
(the opening is the pen's radius there); a candidate is kept when no point of
the pen's surface lies inside a finger or the palm (beyond a contact
tolerance). Run as a script to regenerate the data file shipped with the
package::

    python -m drawbot.grasping.annotate [--out FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drawbot.config.scene import PenSpec
from drawbot.grasping.grasp import Grasp, grasp_pose
from drawbot.grasping.gripper import PANDA_GRIPPER, GripperBoxes
from drawbot.pen_model import SHOULDER_LENGTH, pen_mesh

log = logging.getLogger(__name__)

DATA_FILE = Path(__file__).parent / "data" / "pen_grasps.json"
#: Pen surface points closer than this to a finger's inner face count as contact, not collision [m].
CONTACT_TOLERANCE_M = 3e-4


@dataclass(frozen=True)
class GraspCandidate:
    """A candidate grasp and, when rejected, why ("clip inside right finger")."""

    height_m: float
    azimuth_rad: float
    flip: bool
    opening_m: float
    rejected: str = ""


#: The grasp set is a property of the pen model, shipped as a data file and regenerated from it:
#: its surface samples are drawn with this fixed seed, never the run's, so every run and every
#: regeneration sees the same annotated grasps.
SURFACE_SAMPLE_SEED = 0


@dataclass(frozen=True)
class AnnotationPlan:
    """Where candidates are placed: barrel heights as fractions of the barrel's free length,
    heights on the cap [m above the tip], ``n_azimuth`` palm directions on the barrel and
    ``cap_n_azimuth`` on the cap, both finger orientations each."""

    barrel_fractions: tuple[float, ...] = (0.28, 0.6, 0.92)
    cap_heights_m: tuple[float, ...] = (0.118,)
    n_azimuth: int = 10
    cap_n_azimuth: int = 4


def radius_at(spec: PenSpec, z_m: float) -> float:
    """The pen's radius [m] at ``z_m`` above the tip (body of revolution, clip excluded)."""
    z_cap = spec.length - spec.cap_length
    if z_m < spec.tip_length:
        return spec.tip_apex_radius + (spec.tip_base_radius - spec.tip_apex_radius) * z_m / spec.tip_length
    if z_m < spec.tip_length + SHOULDER_LENGTH:
        s = (z_m - spec.tip_length) / SHOULDER_LENGTH
        return spec.tip_base_radius + s * (spec.barrel_radius - spec.tip_base_radius)
    return spec.barrel_radius if z_m < z_cap else spec.cap_radius


def candidate_heights(spec: PenSpec, plan: AnnotationPlan, gripper: GripperBoxes = PANDA_GRIPPER
                      ) -> list[tuple[float, int]]:
    """(height [m] above the tip, number of azimuths): along the barrel between the shoulder
    and the cap, then on the cap."""
    lo = spec.tip_length + SHOULDER_LENGTH + gripper.pad_half_width_m
    hi = spec.length - spec.cap_length - gripper.pad_half_width_m
    return ([(lo + f * (hi - lo), plan.n_azimuth) for f in plan.barrel_fractions]
            + [(h, plan.cap_n_azimuth) for h in plan.cap_heights_m])


def _surface_points(spec: PenSpec) -> tuple[np.ndarray, np.ndarray]:
    """Dense points on the pen's surface (pen frame) and a part label per point."""
    mesh = pen_mesh(spec, segments=48)
    pts, _ = mesh.sample(20000, np.random.default_rng(SURFACE_SAMPLE_SEED))
    pts = np.vstack([pts, mesh.vertices])
    z_clip = spec.length - spec.clip_length
    radial = np.linalg.norm(pts[:, :2], axis=1)
    is_clip = (pts[:, 2] >= z_clip - 1e-9) & (radial > spec.cap_radius + 1e-5)
    labels = np.where(is_clip, "clip", np.where(pts[:, 2] >= spec.length - spec.cap_length, "cap", "barrel"))
    return pts, labels


def check_candidate(spec: PenSpec, height_m: float, azimuth_rad: float, flip: bool,
                    gripper: GripperBoxes = PANDA_GRIPPER,
                    points: tuple[np.ndarray, np.ndarray] | None = None) -> GraspCandidate:
    """The candidate with its opening and, if the fingers or palm would enter the pen, why."""
    opening = radius_at(spec, height_m)
    pts, labels = points if points is not None else _surface_points(spec)
    if opening > gripper.max_opening_m:
        return GraspCandidate(height_m, azimuth_rad, flip, opening,
                              f"the pen is {2 * opening * 1e3:.1f} mm wide there (the gripper opens "
                              f"{2 * gripper.max_opening_m * 1e3:.0f} mm)")
    T_tcp_pen = grasp_pose(height_m, azimuth_rad, flip).inverse()
    local = T_tcp_pen.apply(pts)
    for name, lo, hi in gripper.boxes(opening):
        inner = np.array([0.0, CONTACT_TOLERANCE_M, 0.0]) if "left" in name else \
            np.array([0.0, -CONTACT_TOLERANCE_M, 0.0]) if "right" in name else np.zeros(3)
        lo_t, hi_t = lo + np.maximum(inner, 0.0), hi + np.minimum(inner, 0.0)
        inside = np.all((local > lo_t) & (local < hi_t), axis=1)
        if inside.any():
            part = str(labels[np.flatnonzero(inside)[0]])
            depth = float(np.max(np.abs(local[inside, 1]) - opening)) if "finger" in name else 0.0
            return GraspCandidate(height_m, azimuth_rad, flip, opening,
                                  f"{part} inside the {name}" + (f" ({depth * 1e3:.1f} mm)" if depth > 0 else ""))
    return GraspCandidate(height_m, azimuth_rad, flip, opening)


def annotate(spec: PenSpec, plan: AnnotationPlan = AnnotationPlan(),
             gripper: GripperBoxes = PANDA_GRIPPER) -> tuple[list[Grasp], list[GraspCandidate]]:
    """The collision-free grasps (indexed in order) and every candidate with its verdict.

    Order: height (lowest first), then azimuth, then flip.
    """
    pts = _surface_points(spec)
    candidates: list[GraspCandidate] = []
    for h, n_az in candidate_heights(spec, plan, gripper):
        for k in range(n_az):
            az = 2 * np.pi * k / n_az
            for flip in (False, True):
                candidates.append(check_candidate(spec, float(h), float(az), flip, gripper, pts))
    grasps = [Grasp(i, c.height_m, c.azimuth_rad, c.flip, grasp_pose(c.height_m, c.azimuth_rad, c.flip))
              for i, c in enumerate(c for c in candidates if not c.rejected)]
    return grasps, candidates


def pen_geometry(spec: PenSpec) -> dict[str, float]:
    """The pen parameters the grasp set depends on (name and colour excluded)."""
    return {f.name: float(getattr(spec, f.name)) for f in dataclasses.fields(spec)
            if f.name not in ("name", "colour", "mass", "lateral_friction")}


def to_json(spec: PenSpec, grasps: list[Grasp], candidates: list[GraspCandidate]) -> dict[str, object]:
    return {
        "pen": pen_geometry(spec),
        "frames": "T_pen_tcp: pen frame at the tip apex, +z to the cap, +x to the clip; TCP +z approach, "
                  "+y finger opening, +x across the pads (along the pen axis)",
        "grasps": [{"index": g.index, "height_m": g.height_m, "azimuth_rad": g.azimuth_rad,
                    "flip": g.flip, "opening_m": next(c.opening_m for c in candidates
                                                      if c.height_m == g.height_m and c.azimuth_rad
                                                      == g.azimuth_rad and c.flip == g.flip),
                    "position": g.T_pen_tcp.position.tolist(),
                    "quaternion_xyzw": g.T_pen_tcp.quaternion.tolist()} for g in grasps],
        "rejected": [{"height_m": c.height_m, "azimuth_rad": c.azimuth_rad, "flip": c.flip,
                      "reason": c.rejected} for c in candidates if c.rejected],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Annotate the grasps of the default pen.")
    parser.add_argument("--out", type=Path, default=DATA_FILE, help="output JSON (default: %(default)s)")
    args = parser.parse_args(argv)
    spec = PenSpec(name="default")
    grasps, candidates = annotate(spec)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(".tmp")
    tmp.write_text(json.dumps(to_json(spec, grasps, candidates), indent=1) + "\n")
    tmp.replace(args.out)
    rejected = [c for c in candidates if c.rejected]
    print(f"{len(grasps)} grasps of {len(candidates)} candidates written to {args.out}; "
          f"{len(rejected)} rejected")
    for c in rejected:
        print(f"  h={c.height_m * 1e3:.0f} mm az={np.degrees(c.azimuth_rad):.0f} deg "
              f"{'flipped' if c.flip else 'upright'}: {c.rejected}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
