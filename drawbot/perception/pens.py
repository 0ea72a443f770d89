"""Registering a pen model to its segment of a depth cloud, around a prior pose.

The pen's asymmetric features make its pose observable: the cap step fixes it
along the axis, the clip fixes the roll about it. Hypotheses are the prior
pose turned about the pen axis (``roll_hypotheses`` of them) and shifted along
it (``axial_offsets_m``), plus optionally the FPFH + RANSAC global estimate;
all are refined by a coarse ICP, the best few by a fine ICP, and the fittest
wins. When the clip is not seen the roll is not reported as a measurement:
the estimate keeps the prior's roll and says so (``roll_observable``).
"""

from __future__ import annotations

import functools
import logging
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from drawbot.config.scene import PenSpec
from drawbot.errors import PerceptionError
from drawbot.geometry.pose import Pose
from drawbot.geometry.rotation import quat_about_z
from drawbot.pen_model import TriangleMesh, pen_mesh
from drawbot.perception.register import (
    ROLL_OBSERVABLE_RAD,
    Fit,
    ModelCloud,
    PositionPrior,
    Registration,
    RollProfile,
    SceneCloud,
    axis_angle_between,
    evaluate_fit,
    icp,
    ransac_hypothesis,
    roll_about_z,
    roll_profile,
    truncated_cost,
    with_roll_of,
)
from drawbot.perception.templates import Template, TemplateMode, view_template

log = logging.getLogger(__name__)


@functools.lru_cache(maxsize=16)
def pen_model(spec: PenSpec, seed: int = 0) -> tuple[TriangleMesh, ModelCloud]:
    """The pen's mesh and dense model samples drawn with ``seed`` (cached per spec and seed)."""
    mesh = pen_mesh(spec, segments=48)
    return mesh, ModelCloud.from_mesh(mesh, n=30000, seed=seed)


@dataclass(frozen=True)
class RegistrationConfig:
    """Settings of :func:`register_model`; lengths [m], angles [rad].

    ``template``: the viewpoint template's sampling; ``roll_hypotheses`` ×
    ``axial_offsets_m``: starting poses around the prior; ``global_search``
    adds the FPFH + RANSAC estimate (``ransac_iterations``) when it lands
    within ``global_gate_m`` / ``global_gate_rad`` of the prior; the coarse ICP
    runs on at most ``coarse_points`` scene points, its first stage from every
    start, the later ones from the ``prune_to`` best; the fine ICP from the
    ``keep_best`` best (on ``fine_points`` scene points, then ``polish_iterations`` on all of
    them: each of them, or with ``polish_best`` only the one that scores best); ``inlier_m``
    scores; ``noise_sigma_m`` weighs the point terms against a position prior.
    """

    template: TemplateMode = "uneven"
    roll_hypotheses: int = 12
    axial_offsets_m: tuple[float, ...] = (0.0,)
    global_search: bool = True
    ransac_iterations: int = 20000
    inlier_m: float = 0.0015
    noise_sigma_m: float = 0.0005
    template_points: int = 1500
    template_weight: float = 1.0
    keep_best: int = 3
    prune_to: int = 5
    coarse_points: int = 300
    min_points: int = 60
    coarse_schedule_m: tuple[float, ...] = (0.008, 0.004)
    fine_schedule_m: tuple[float, ...] = (0.002, 0.0012)
    global_gate_m: float = 0.02
    global_gate_rad: float = float(np.radians(20.0))
    seed: int = 0
    upright: bool = False  # move only on the table: x, y, the turn about z (a resting target)
    coarse_template_points: int = 0  # coarse ICP's template size (0: template_points)
    fine_iterations: int = 8  # per stage of fine_schedule_m
    fine_stop: tuple[float, float] = (1e-6, 1e-7)  # a fine stage ends below this step (rad, m)
    fine_points: int = 0  # fine ICP on at most this many scene points (0: all) ...
    polish_iterations: int = 0  # ... then this many at the last gate on all of them
    polish_best: bool = False  # polish only the fine pose that scores best (not each of keep_best)
    roll_points: int = 0  # the roll profile on at most this many scene points (0: all)
    roll_scan: int = 0  # >0: coarse from the prior's roll, then this many turns scored
    global_above_cost: float = 0.0  # >0: RANSAC only when the best prior-based cost is above


def register_pen(
    points: npt.ArrayLike,
    spec: PenSpec,
    eye_world: npt.ArrayLike,
    T_prior: Pose,
    config: RegistrationConfig = RegistrationConfig(),
    position_prior: PositionPrior | None = None,
    visible: Callable[[np.ndarray], np.ndarray] | None = None,
    what: str | None = None,
) -> Registration:
    """Register pen ``spec`` to ``points`` (N, 3) [m], world frame, seen from ``eye_world``.

    ``T_prior`` is the expected T_world_pen (the rack slot, the assumed grasp);
    ``position_prior`` optionally pins the apex (a pen seated in the rack);
    ``visible`` masks template points the camera cannot see (world points →
    bool). Raises PerceptionError naming ``what`` (default the pen) when there
    are too few points.
    """
    mesh, model = pen_model(spec, config.seed)
    return register_model(
        points,
        mesh,
        model,
        eye_world,
        T_prior,
        config,
        position_prior,
        visible,
        what or f"pen '{spec.name}'",
    )


def register_model(
    points: npt.ArrayLike,
    mesh: TriangleMesh,
    model: ModelCloud,
    eye_world: npt.ArrayLike,
    T_prior: Pose,
    config: RegistrationConfig = RegistrationConfig(),
    position_prior: PositionPrior | None = None,
    visible: Callable[[np.ndarray], np.ndarray] | None = None,
    what: str = "model",
) -> Registration:
    """Register ``mesh`` (dense samples ``model``) to ``points``; see :func:`register_pen`.

    Hypotheses turn ``T_prior`` about its own z axis, so the model's z axis
    should be its axis of (near) symmetry: a pen's axis, an object's up.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {pts.shape}")
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) < config.min_points:
        raise PerceptionError(f"{what}: {len(pts)} points, need {config.min_points} to register")
    t0 = time.perf_counter()
    search = _Search(
        mesh,
        model,
        np.asarray(eye_world, dtype=float).reshape(3),
        pts,
        config,
        position_prior,
        visible,
    )
    coarse, n_starts = search.coarse_search(T_prior)
    log.debug("%s: coarse costs %s", what, [round(c[0], 3) for c in coarse])
    fine = sorted(
        (search.fine(T, source, not config.polish_best) for _, T, source in coarse[: config.keep_best]),
        key=lambda f: f[0].cost,
    )
    fit, T_best, source = fine[0]
    if config.polish_best and search.polishes:
        fit, T_best, source = search.polish(T_best, source)
    profile = roll_profile(search.roll_scene, model, T_best, config.inlier_m)
    observable = profile.spread_rad <= ROLL_OBSERVABLE_RAD
    if not observable:
        T_best = _resolve_roll(search, profile, T_best, T_prior)
    log.debug(
        "%s: score %.3f (fit %.3f, cov %.3f), rmse %.2f mm, roll spread %.0f deg, %.3f s",
        what,
        fit.score,
        fit.fitness,
        fit.coverage,
        fit.rmse_m * 1e3,
        np.degrees(profile.spread_rad),
        time.perf_counter() - t0,
    )
    return Registration(
        T_best,
        fit.fitness,
        fit.coverage,
        fit.rmse_m,
        fit.score,
        fit.cost,
        len(pts),
        profile.spread_rad,
        observable,
        n_starts,
        source,
    )


class _Search:
    """One registration's scene, model and settings: hypotheses, coarse and fine refinement."""

    def __init__(
        self,
        mesh: TriangleMesh,
        model: ModelCloud,
        eye: np.ndarray,
        pts: np.ndarray,
        config: RegistrationConfig,
        prior: PositionPrior | None,
        visible: Callable[[np.ndarray], np.ndarray] | None,
    ) -> None:
        self.mesh, self.model, self.eye, self.config = mesh, model, eye, config
        self.prior, self.visible = prior, visible
        self.scene = SceneCloud.build(pts, eye)
        self.rng = np.random.default_rng(config.seed)
        self.coarse_scene = _subsample(self.scene, config.coarse_points, self.rng)
        # The other subsamples draw from their own stream: the templates' stays as it was.
        sub_rng = np.random.default_rng([config.seed, 1])
        self.fine_scene = _subsample(self.scene, config.fine_points, sub_rng)
        self.roll_scene = _subsample(self.scene, config.roll_points, sub_rng)
        self.n_template = int(np.clip(len(pts), 300, config.template_points))
        self.n_coarse_template = (
            min(self.n_template, config.coarse_template_points)
            if config.coarse_template_points > 0
            else self.n_template
        )

    def template(self, T: Pose, n: int | None = None) -> Template:
        return view_template(
            self.mesh, T, self.eye, n or self.n_template, self.rng, self.config.template,
            self.visible,
        )

    def coarse_search(self, T_prior: Pose) -> tuple[list[tuple[float, Pose, str]], int]:
        """Coarse poses (cost, T_world_obj, source), best first, and how many were scored.

        Every start gets the first coarse stage; with ``roll_scan`` the starts keep the
        prior's roll and each result is then scored turned about its axis instead. The
        ``prune_to`` best go on to the later stages. With ``global_above_cost`` the RANSAC
        start joins only when the best prior-based pose costs more than that.
        """
        cfg = self.config
        fallback = cfg.global_search and cfg.global_above_cost > 0
        found, n = self._coarse_from(self.starts(T_prior, cfg.global_search and not fallback))
        if fallback and found[0][0] > cfg.global_above_cost:
            more, m = self._coarse_from(self.global_start(T_prior))
            found, n = _ranked(found + more), n + m
        return found, n

    def _coarse_from(
        self, starts: list[tuple[Pose, str]]
    ) -> tuple[list[tuple[float, Pose, str]], int]:
        """The coarse stages from ``starts`` (see :meth:`coarse_search`), ranked."""
        cfg = self.config
        if not starts:
            return [], 0
        first, rest = cfg.coarse_schedule_m[:1], cfg.coarse_schedule_m[1:]
        found = _ranked(self.coarse(T, source, first) for T, source in starts)
        if cfg.roll_scan > 0:
            found = _ranked(t for _, T, source in found for t in self.turns(T, source))
        n_scored = len(found)
        if rest:
            found = _ranked(self.coarse(T, source, rest) for _, T, source in found[: cfg.prune_to])
        return found, n_scored

    def turns(self, T: Pose, source: str) -> list[tuple[float, Pose, str]]:
        """``T`` turned about its own z axis by ``roll_scan`` even steps, each with its truncated
        scene cost on the coarse subsample at the last coarse gate."""
        n, tau = self.config.roll_scan, self.config.coarse_schedule_m[-1]
        out = []
        for k in range(n):
            Tk = T @ Pose((0.0, 0.0, 0.0), quat_about_z(2 * np.pi * k / n))
            R, t = Tk.R, np.array(Tk.position)
            dist = self.model.tree.query((self.coarse_scene.points - t) @ R, distance_upper_bound=tau)[0]
            out.append((float(np.mean(truncated_cost(dist, tau))), Tk, source))
        return out

    def starts(self, T_prior: Pose, with_global: bool) -> list[tuple[Pose, str]]:
        """The prior turned about and shifted along its z axis (with ``roll_scan``, the prior's
        roll only), and when ``with_global`` the gated RANSAC estimate."""
        cfg = self.config
        n = 1 if cfg.roll_scan > 0 else max(1, cfg.roll_hypotheses)
        starts = [
            (T_prior @ Pose((0.0, 0.0, dz), quat_about_z(2 * np.pi * k / n)), "prior")
            for dz in cfg.axial_offsets_m
            for k in range(n)
        ]
        return starts + (self.global_start(T_prior) if with_global else [])

    def global_start(self, T_prior: Pose) -> list[tuple[Pose, str]]:
        """The FPFH + RANSAC estimate when it lands within the gates of the prior, else none."""
        cfg = self.config
        T_g = ransac_hypothesis(
            self.template(T_prior), self.scene, iterations=cfg.ransac_iterations, seed=cfg.seed
        )
        if T_g is not None and (
            T_g.distance_to(T_prior) < cfg.global_gate_m
            and axis_angle_between(T_g, T_prior) < cfg.global_gate_rad
        ):
            return [(T_g, "ransac")]
        return []

    def coarse(
        self, T_start: Pose, source: str, schedule_m: tuple[float, ...]
    ) -> tuple[float, Pose, str]:
        cfg = self.config
        tpl = self.template(T_start, self.n_coarse_template)
        T = icp(
            self.coarse_scene,
            self.model,
            tpl,
            T_start,
            schedule_m,
            5,
            self.prior,
            cfg.template_weight,
            cfg.noise_sigma_m,
            cfg.upright,
        )
        return evaluate_fit(self.coarse_scene, self.model, tpl, T, cfg.inlier_m).cost, T, source

    def fine(self, T_coarse: Pose, source: str, polish: bool = True) -> tuple[Fit, Pose, str]:
        """Fine ICP from ``T_coarse`` on the fine subsample, then (``polish``) on every point;
        scored on every point."""
        cfg = self.config
        tpl = self.template(T_coarse)
        T = self._fine_icp(self.fine_scene, tpl, T_coarse, cfg.fine_schedule_m, cfg.fine_iterations)
        if polish and self.polishes:
            T = self._fine_icp(self.scene, tpl, T, cfg.fine_schedule_m[-1:], cfg.polish_iterations)
        return self._scored(T, source)

    @property
    def polishes(self) -> bool:
        """Whether a fine pose is polished on every point (the fine ICP ran on a subsample)."""
        return self.fine_scene is not self.scene and self.config.polish_iterations > 0

    def polish(self, T_fine: Pose, source: str) -> tuple[Fit, Pose, str]:
        """The polish of :meth:`fine` alone, from ``T_fine`` (with its own template), scored;
        only where :attr:`polishes`."""
        cfg = self.config
        T = self._fine_icp(self.scene, self.template(T_fine), T_fine, cfg.fine_schedule_m[-1:],
                           cfg.polish_iterations)
        return self._scored(T, source)

    def _scored(self, T: Pose, source: str) -> tuple[Fit, Pose, str]:
        return evaluate_fit(self.scene, self.model, self.template(T), T, self.config.inlier_m), T, source

    def _fine_icp(
        self, scene: SceneCloud, tpl: Template, T0: Pose, schedule_m: tuple[float, ...], n: int
    ) -> Pose:
        cfg = self.config
        return icp(
            scene,
            self.model,
            tpl,
            T0,
            schedule_m,
            n,
            self.prior,
            cfg.template_weight,
            cfg.noise_sigma_m,
            cfg.upright,
            cfg.fine_stop,
        )


def _ranked(items: Iterable[tuple[float, Pose, str]]) -> list[tuple[float, Pose, str]]:
    """(cost, pose, source) items, lowest cost first (stable)."""
    return sorted(items, key=lambda c: c[0])


def _subsample(scene: SceneCloud, n: int, rng: np.random.Generator) -> SceneCloud:
    """At most ``n`` of the scene's points (all of them when ``n`` is 0 or not fewer), in order."""
    if n <= 0 or len(scene.points) <= n:
        return scene
    sub = np.sort(rng.choice(len(scene.points), n, replace=False))
    return SceneCloud(scene.points[sub], scene.normals[sub], cKDTree(scene.points[sub]))


def _resolve_roll(search: _Search, profile: RollProfile, T_best: Pose, T_prior: Pose) -> Pose:
    """The pose to report when the roll is not observable.

    A (near) body of revolution — most turns fit as well — keeps the prior's
    roll. A discrete symmetry — a few equally good turns, like a box's
    quarter turns — takes the good turn nearest the prior's roll, refined.
    """
    close = profile.costs <= profile.costs.min() + profile.margin
    if close.mean() > 0.5:
        return with_roll_of(T_best, T_prior)
    want = roll_about_z(T_best, T_prior)
    turns = profile.offsets_rad[close]
    turn = float(turns[np.argmin(np.abs(np.angle(np.exp(1j * (turns - want)))))])
    return search.fine(T_best @ Pose((0.0, 0.0, 0.0), quat_about_z(turn)), "")[1]
