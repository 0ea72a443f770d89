"""The value types of common-grasp reasoning: the task's key poses, options, verdicts, results,
and the collision-check protocol the belief world provides."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import numpy.typing as npt

from drawbot.geometry import Pose
from drawbot.grasping.grasp import Grasp
from drawbot.planning.penposes import PenPoseSequence


class SceneChecks(Protocol):
    """Collision checks of the belief world (``sim.scene_checks.BeliefChecks``), under the rule
    the skills execute with: a penetrating contact counts, and a held pen keeps its clearance
    to the table always and to the target unless it may touch it (``touch_m`` > 0)."""

    def free_hand_ok(self, q: npt.ArrayLike) -> bool: ...

    def free_hand(self, q: npt.ArrayLike) -> str | None: ...

    def holding_ok(self, q: npt.ArrayLike, T_tcp_pen: Pose, T_world_tcp: np.ndarray | None = None,
                   touch_m: float = 0.0) -> bool: ...

    def holding(self, q: npt.ArrayLike, T_tcp_pen: Pose, touch_m: float = 0.0) -> str | None: ...

    def free_hand_ok_batch(self, Q: npt.ArrayLike, stop_at_collision: bool = False) -> np.ndarray:
        """(B,) ``free_hand_ok`` of each row of ``Q`` (B, n); with ``stop_at_collision`` the
        first row in collision and all after it are False."""
        ...

    def holding_ok_batch(self, Q: npt.ArrayLike, T_tcp_pen: Pose, touch_m: float = 0.0,
                         stop_at_collision: bool = False) -> np.ndarray:
        """(B,) ``holding_ok`` of each row of ``Q`` (B, n), as ``free_hand_ok_batch``."""
        ...


@dataclass(frozen=True)
class ReasoningProblem:
    """The key poses of one pen's task, world frame.

    T_world_pen_pick: the pen where it stands (rack or table); approach_m: pre-pick
    back-off along the TCP's -z; lift_m: lift after the pick (world +z);
    inspections: candidate pen poses for in-hand inspection (any one will do);
    strokes: the drawing pen-pose sequences; hover_m: the pen-up height along the
    pen axis above each stroke's first and last pose; q_home: (7,) where the arm starts.
    """

    T_world_pen_pick: Pose
    inspections: tuple[Pose, ...]
    strokes: tuple[PenPoseSequence, ...]
    q_home: np.ndarray
    approach_m: float = 0.08
    lift_m: float = 0.10
    hover_m: float = 0.03

    @property
    def n_pen_poses(self) -> int:
        return int(sum(len(s) for s in self.strokes))


@dataclass(frozen=True)
class ReasoningOptions:
    chunk_size: int = 16
    max_joint_step_rad: float = 0.2
    max_roll_rad: float = np.radians(10.0)
    roll_step_rad: float = np.radians(2.5)
    n_random_seeds: int = 4
    seed: int = 0
    global_iterations: int = 60
    track_iterations: int = 12
    n_roll_candidates: int = 24  # base rolls about the pen axis considered per stroke (15 deg apart)
    n_base_rolls: int = 24  # of which this many, least hand turn first, are tried
    touch_m: float = 0.002  # the held pen may touch the drawn-on target this deep (tip contact)


@dataclass(frozen=True, eq=False)
class GraspVerdict:
    """The outcome for one grasp: common or not, why not, and the key IK solutions."""

    grasp: Grasp
    common: bool
    reason: str = ""
    stage: str = ""
    q: dict[str, np.ndarray] = field(default_factory=dict)
    q_strokes: tuple[np.ndarray, ...] = ()
    rolls: tuple[np.ndarray, ...] = ()
    inspection_index: int = -1
    progress: float = 0.0  # fraction of the key poses passed (for "nearest" summaries)
    miss_m: float = float("nan")
    t_s: float = 0.0  # seconds from the start of reasoning until this verdict was known

    def describe(self) -> str:
        return f"grasp {self.grasp.index}: common" if self.common else self.reason


@dataclass(frozen=True)
class ReasoningResult:
    verdicts: tuple[GraspVerdict, ...]
    n_grasps: int
    time_s: float

    @property
    def common(self) -> list[GraspVerdict]:
        return [v for v in self.verdicts if v.common]

    @property
    def rejected(self) -> list[GraspVerdict]:
        return [v for v in self.verdicts if not v.common]

    def failure_summary(self) -> str:
        """One line saying why no grasp is common, naming the pose most grasps failed at."""
        if not self.verdicts:
            return "no grasps to reason about: the grasp set is empty"
        best = max(self.verdicts, key=lambda v: (v.progress, -np.nan_to_num(v.miss_m, nan=1e9)))
        counts: dict[str, int] = {}
        for v in self.rejected:
            counts[v.stage] = counts.get(v.stage, 0) + 1
        stages = ", ".join(f"{n} at the {s}" for s, n in sorted(counts.items(), key=lambda kv: -kv[1]))
        where = re.search(r"no IK at (?:the )?(.+?)(?: pose)? \(nearest miss", best.reason)
        if where and np.isfinite(best.miss_m):
            head = (f"no grasp reaches the {where.group(1)}: nearest miss {best.miss_m * 1e3:.0f} mm "
                    f"(grasp {best.grasp.index})")
        else:
            head = f"the furthest grasp, {best.describe()}"
        return f"no common grasp among {len(self.verdicts)}: {head}; rejected {stages}"
