"""A pen-pose sequence parameterised by the tip's arc length, for control loops.

The drawing controller asks for the pen pose at an arc length [m] along the stroke
in every control step: positions are interpolated linearly between the stroke's
points and orientations slerped (:func:`drawbot.geometry.rotation.slerp`, plain
numpy: scipy's ``Rotation`` costs tens of microseconds per call).
"""

from __future__ import annotations

import bisect

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from drawbot.geometry.pose import Pose
from drawbot.geometry.rotation import slerp


class PoseTrack:
    """Pen poses T_world_pen (N, 4, 4) [m], world frame, looked up by tip arc length s [m].

    ``arc`` (N,) is the tip's arc length at each pose (0 at the first); ``quat`` (N, 4) the
    orientations (xyzw) in one hemisphere, so neighbours slerp the short way."""

    def __init__(self, T_world_pen: npt.ArrayLike) -> None:
        T = np.asarray(T_world_pen, dtype=float)
        if T.ndim != 3 or T.shape[1:] != (4, 4) or len(T) == 0:
            raise ValueError(f"T_world_pen must have shape (N, 4, 4) with N >= 1, got {T.shape}")
        self.T = T
        tips = T[:, :3, 3]
        self.arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(tips, axis=0), axis=1))])
        q = Rotation.from_matrix(T[:, :3, :3]).as_quat()
        for k in range(1, len(q)):  # one hemisphere, so neighbours slerp the short way
            if q[k] @ q[k - 1] < 0.0:
                q[k] = -q[k]
        self.quat = q
        # Plain lists and per-segment steps for the lookups done every control step.
        self._arc = self.arc.tolist()
        self._last = len(self._arc) - 1
        self._tips = tips.copy()
        self._steps = np.diff(tips, axis=0)
        self.start = self.at(0.0)  # the pen pose at the stroke's first point

    def advance(self, s: float, ds: float, max_turn_rad: float, here: Pose | None = None) -> float:
        """``s + ds`` [m], shortened so the pen turns by at most ``max_turn_rad`` (at a box edge
        the tip barely moves while the pen swings round). ``here`` is ``at(s)`` if known."""
        here = self.at(s) if here is None else here
        for _ in range(8):
            if here.angle_to(self.at(s + ds)) <= max_turn_rad:
                break
            ds *= 0.5
        return s + ds

    def swings(self, min_turn_rad: float, span_m: float) -> list[tuple[float, float]]:
        """Arc-length intervals (s_a, s_b) [m] where the pen's axis tilts by at least
        ``min_turn_rad`` at more than ``min_turn_rad / span_m`` per metre of tip travel: sharp edges.

        Runs of such steps less than ``span_m`` apart are one interval, and an interval is an
        edge only when the axis after it is at least ``min_turn_rad`` from the axis before it: a
        groove or a ridge narrower than ``span_m`` (a seam between a ball's panels, 0.7 mm deep,
        whose normals turn 47 deg one way and 31 deg back within 0.7 mm) is no edge to swing
        round. Only the axis counts: a roll about the pen's own axis (the hand unwinding on a
        closed curve) turns the pen in place, with the tip where it is."""
        if min_turn_rad <= 0 or len(self.quat) < 2:
            return []
        axis = self.T[:, :3, 2]
        turn = np.arccos(np.clip(np.sum(axis[:-1] * axis[1:], axis=1), -1.0, 1.0))
        travel = np.diff(self.arc)
        sharp = turn > (min_turn_rad / span_m) * travel + 1e-9
        runs: list[list[int]] = []  # [first step, last step] of each run, merged across short gaps
        i = 0
        while i < len(sharp):
            if not sharp[i]:
                i += 1
                continue
            j = i
            while j + 1 < len(sharp) and sharp[j + 1]:
                j += 1
            if runs and self.arc[i] - self.arc[runs[-1][1] + 1] < span_m:
                runs[-1][1] = j
            else:
                runs.append([i, j])
            i = j + 1
        out: list[tuple[float, float]] = []
        for i, j in runs:
            net = float(np.arccos(np.clip(axis[i] @ axis[j + 1], -1.0, 1.0)))
            if float(turn[i:j + 1].sum()) >= min_turn_rad and net >= min_turn_rad:
                out.append((float(self.arc[i]), float(self.arc[j + 1])))
        return out

    def index(self, s: float) -> int:
        """The index of the pose at or before arc length ``s`` [m] (clamped to the sequence)."""
        return min(self._last, max(0, bisect.bisect_right(self._arc, s) - 1))

    def at(self, s: float) -> Pose:
        """T_world_pen at arc length ``s`` [m]: the last pose past the end."""
        k = self.index(s)
        if k >= self._last:
            return Pose(self.T[-1, :3, 3], self.quat[-1])
        a0, a1 = self._arc[k], self._arc[k + 1]
        span = a1 - a0
        u = 0.0 if span <= 0 else min(1.0, max(0.0, (s - a0) / span))
        pos = self._tips[k] + u * self._steps[k]
        return Pose(pos, slerp(self.quat[k], self.quat[k + 1], u))
