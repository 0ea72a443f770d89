"""Error detection while drawing: what the plant reports against what the belief predicts.

Each rule returns the reason drawing stops, or None. The reasons name the stroke and
the point ("excess force 14.2 N at stroke 0 point 31"), and a contact far past the
believed surface names its cause (:data:`MOVED_IN_HAND`), which skipping points
cannot recover.
"""

from __future__ import annotations

from collections.abc import Callable

from drawbot.control.drawing_config import DrawingConfig

MAX_IK_RESIDUAL_M = 0.001  # the arm's solved TCP this far from the set-point: it cannot follow
MOVED_IN_HAND = "the pen has moved in the hand"
PRESSING_SHARE = 0.6  # of the target force: the approach has met the surface
LOW_SHARE = 0.25  # of the target force: too little, for loss_time = contact lost


class ErrorDetector:
    """The rules, with the one piece of state they need: since when [s] the force has been low."""

    def __init__(self, config: DrawingConfig, stroke: int) -> None:
        self.config = config
        self.stroke = stroke
        self.low_since: float | None = None

    def reset(self) -> None:
        """Forget a low force (a new approach starts)."""
        self.low_since = None

    def check(self, k: int, force_n: float, t_s: float, deviation_m: Callable[[], float]) -> str | None:
        """While tracing at point ``k``: excess force, contact lost (the filtered ``force_n``
        [N] low since longer than ``loss_time_s`` at time ``t_s``), or a tip deviation across
        the surface (``deviation_m()`` [m], asked only when the force is fine)."""
        cfg, si = self.config, self.stroke
        if force_n > cfg.max_force_n:
            return f"excess force {force_n:.1f} N at stroke {si} point {k}"
        if force_n < LOW_SHARE * cfg.force_n:
            self.low_since = t_s if self.low_since is None else self.low_since
            if t_s - self.low_since > cfg.loss_time_s:
                return f"contact lost at stroke {si} point {k} ({force_n:.2f} N)"
        else:
            self.low_since = None
        tangential = deviation_m()
        if tangential > cfg.max_deviation_m:
            return f"TCP deviation {tangential * 1e3:.1f} mm at stroke {si} point {k}"
        return None

    def contact_too_deep(self, k: int, depth_m: float) -> str | None:
        """At the first contact of an approach, the commanded tip ``depth_m`` [m] past the
        believed surface: further than ``max_contact_depth_m`` means the pen is not where the
        belief has it in the hand."""
        if depth_m > self.config.max_contact_depth_m:
            return (f"{MOVED_IN_HAND}: contact {depth_m * 1e3:.1f} mm past the "
                    f"believed surface at stroke {self.stroke} point {k}")
        return None

    def never_reached(self, k: int, depth_m: float) -> str:
        """The approach went its whole depth ``depth_m`` [m] without meeting the surface."""
        return (f"force never reached at stroke {self.stroke} point {k} "
                f"({depth_m * 1e3:.0f} mm past the believed surface)")

    @staticmethod
    def ik_residual(k: int, residual_m: float) -> str | None:
        """The arm's solution ``residual_m`` [m] from the TCP set-point at point ``k``."""
        if residual_m > MAX_IK_RESIDUAL_M:
            return f"the arm cannot follow the stroke at point {k} (IK residual {residual_m * 1e3:.1f} mm)"
        return None
