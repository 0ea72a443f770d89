"""Model-to-cloud registration: hypotheses, point-to-plane ICP, fitness, roll observability.

A registration aligns a model (a triangle mesh in its own frame) with a
segmented scene cloud (world frame) and returns ``T_world_obj``. The search is
multi-hypothesis: starting poses come from priors (a rack slot, the assumed
grasp) and optionally from FPFH + RANSAC global registration (Open3D); each is
refined by point-to-plane ICP and scored by its fitness. ICP minimises two
point-to-plane terms: the viewpoint template against the scene (the paper's
direction, normals from the scene) and the scene against the full model
(exact model normals); a Gaussian prior on the model origin's position may be
added. The rotation about the model's z axis (a pen's roll) is tested for
observability from the information the residuals carry about it.
"""

from __future__ import annotations

import functools
import logging
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from drawbot.geometry.pose import Pose
from drawbot.pen_model import TriangleMesh
from drawbot.perception.templates import Template

log = logging.getLogger(__name__)

#: A roll (about the model z axis) the data leave open by more than this is unobservable [rad].
ROLL_OBSERVABLE_RAD = float(np.radians(30.0))
#: Largest rotation [rad] of one ICP step.
MAX_STEP_RAD = 0.2


@dataclass(frozen=True, eq=False)
class ModelCloud:
    """Dense samples of a model surface: ``points`` (N, 3) [m], ``normals`` (N, 3), model frame."""

    points: np.ndarray
    normals: np.ndarray
    tree: cKDTree

    @staticmethod
    def from_mesh(mesh: TriangleMesh, n: int = 20000, seed: int = 0) -> ModelCloud:
        pts, nrm = mesh.sample(n, np.random.default_rng(seed))
        return ModelCloud(pts, nrm, cKDTree(pts))


@dataclass(frozen=True)
class PositionPrior:
    """A Gaussian prior on the model origin's world position: mean (3,) [m], sigma (3,) [m]."""

    mean_m: tuple[float, float, float]
    sigma_m: tuple[float, float, float]


@dataclass(frozen=True, eq=False)
class Registration:
    """The best hypothesis after refinement.

    ``fitness``: fraction of template points with a scene point within
    ``inlier_m``; ``coverage``: fraction of scene points within ``inlier_m`` of
    the model; ``rmse_m``: point-to-plane RMS of the scene inliers; ``score`` =
    mean of fitness and coverage. ``roll_std_rad`` is the 1-sigma of the
    rotation about the model z axis implied by the residual information
    (inf for a body of revolution); ``roll_observable`` is False when it is
    above :data:`ROLL_OBSERVABLE_STD_RAD` or a hypothesis with another roll
    scores as well — the roll in ``T_world_obj`` is then not a measurement.
    """

    T_world_obj: Pose
    fitness: float
    coverage: float
    rmse_m: float
    score: float
    cost: float
    n_scene: int
    roll_spread_rad: float
    roll_observable: bool
    n_hypotheses: int
    source: str


def skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _rodrigues(w: np.ndarray) -> np.ndarray:
    th = float(np.linalg.norm(w))
    if th < 1e-12:
        return np.eye(3) + skew(w)
    K = skew(w / th)
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K


def _as_rt(T: Pose) -> tuple[np.ndarray, np.ndarray]:
    return T.R, np.array(T.position)


def _from_rt(R: np.ndarray, t: np.ndarray) -> Pose:
    U, _, Vt = np.linalg.svd(R)
    M = np.eye(4)
    M[:3, :3] = U @ Vt
    M[:3, 3] = t
    return Pose.from_matrix(M)


@dataclass
class _Pairs:
    p: np.ndarray  # model points in the world (K, 3)
    q: np.ndarray  # scene points (K, 3)
    n: np.ndarray  # unit normals, world (K, 3)

    def jacobian(self, centre: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Point-to-plane residuals (K,) and their Jacobian (K, 6) for a twist (omega, v)
        rotating about ``centre`` (default the world origin)."""
        a = self.p if centre is None else self.p - centre
        n = self.n
        J = np.empty((len(a), 6))
        # a × n written out (np.cross's own operations, without its axis handling)
        J[:, 0] = a[:, 1] * n[:, 2] - a[:, 2] * n[:, 1]
        J[:, 1] = a[:, 2] * n[:, 0] - a[:, 0] * n[:, 2]
        J[:, 2] = a[:, 0] * n[:, 1] - a[:, 1] * n[:, 0]
        J[:, 3:] = n
        r = np.einsum("ij,ij->i", self.n, self.p - self.q)
        return J, r


def _model_pairs(
    scene: np.ndarray, model: ModelCloud, R: np.ndarray, t: np.ndarray, d_max: float
) -> tuple[_Pairs, np.ndarray]:
    """Scene → model nearest pairs within ``d_max``; also every scene point's distance (inf beyond)."""
    local = (scene - t) @ R
    dist, idx = model.tree.query(local, distance_upper_bound=d_max)
    ok = np.isfinite(dist)
    return _Pairs(model.points[idx[ok]] @ R.T + t, scene[ok], model.normals[idx[ok]] @ R.T), dist


def _template_pairs(
    template: Template,
    scene: np.ndarray,
    scene_normals: np.ndarray,
    scene_tree: cKDTree,
    R: np.ndarray,
    t: np.ndarray,
    d_max: float,
) -> tuple[_Pairs, np.ndarray]:
    pw = template.points @ R.T + t
    dist, idx = scene_tree.query(pw, distance_upper_bound=d_max)
    ok = np.isfinite(dist)
    return _Pairs(pw[ok], scene[idx[ok]], scene_normals[idx[ok]]), dist


@dataclass(frozen=True, eq=False)
class SceneCloud:
    """A segmented scene cloud ready for registration: points, normals toward the camera, KD-tree."""

    points: np.ndarray
    normals: np.ndarray
    tree: cKDTree

    @staticmethod
    def build(points: npt.ArrayLike, eye_world: npt.ArrayLike, knn: int = 12) -> SceneCloud:
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f"points must have shape (N, 3), got {pts.shape}")
        tree = cKDTree(pts)
        k = min(knn, len(pts))
        _, idx = tree.query(pts, k=k)
        nb = pts[idx.reshape(len(pts), k)]
        centred = nb - nb.mean(axis=1, keepdims=True)
        cov = np.einsum("nki,nkj->nij", centred, centred)
        _, vecs = np.linalg.eigh(cov)
        nrm = vecs[:, :, 0]
        to_eye = np.asarray(eye_world, dtype=float).reshape(1, 3) - pts
        nrm[np.einsum("ij,ij->i", nrm, to_eye) < 0] *= -1.0
        return SceneCloud(pts, nrm, tree)


def icp(
    scene: SceneCloud,
    model: ModelCloud,
    template: Template | None,
    T0: Pose,
    schedule_m: tuple[float, ...] = (0.006, 0.003, 0.0015),
    iterations: int = 8,
    prior: PositionPrior | None = None,
    template_weight: float = 1.0,
    noise_sigma_m: float = 0.0005,
    upright: bool = False,
    stop: tuple[float, float] = (1e-6, 1e-7),
) -> Pose:
    """Gauss-Newton point-to-plane ICP from ``T0``; returns the refined T_world_obj.

    Each stage of ``schedule_m`` rejects pairs farther apart than its distance
    and runs ``iterations`` steps. Terms: scene → model (always), template →
    scene (when ``template`` is given; rescaled to the scene pair count, times
    ``template_weight``), each pair a measurement of ``noise_sigma_m``, and
    the position ``prior`` with its own sigma. ``upright``: the pose moves only on the
    table (x, y and the turn about world z; an object resting on a face keeps its tilt and
    height, which noise on a scan's curved sides would otherwise turn by up to a degree).
    ``stop`` = (rad, m): a stage ends early once a step turns and moves less than these.
    """
    R, t = _as_rt(T0)
    free = np.array([2, 3, 4]) if upright else np.arange(6)
    # Twists rotate about the scene's centroid: a step along an unconstrained direction
    # (a pen's roll) then turns the model in place instead of swinging it about the origin.
    c = scene.points.mean(axis=0)
    use_template = template is not None and template_weight > 0 and len(template) > 0
    for d_max in schedule_m:
        for _ in range(iterations):
            H = np.zeros((6, 6))
            g = np.zeros(6)
            scene_pairs = _model_pairs(scene.points, model, R, t, d_max)[0]
            terms = [(scene_pairs, 1.0)]
            if use_template:
                assert template is not None
                tp = _template_pairs(
                    template, scene.points, scene.normals, scene.tree, R, t, d_max
                )[0]
                terms.append((tp, template_weight * len(scene_pairs.p) / max(len(tp.p), 1)))
            for pr, w in terms:
                if len(pr.p) < 6:
                    continue
                J, r = pr.jacobian(c)
                scale = w / noise_sigma_m**2
                H += scale * J.T @ J
                g += scale * J.T @ r
            if prior is not None:
                sig = np.asarray(prior.sigma_m, dtype=float)
                Jp = np.hstack([-skew(t - c), np.eye(3)]) / sig[:, None]
                rp = (t - np.asarray(prior.mean_m)) / sig
                H += Jp.T @ Jp
                g += Jp.T @ rp
            if not np.any(H):
                return _from_rt(R, t)
            Hf = H[np.ix_(free, free)]
            damping = 1e-6 * np.trace(Hf) * np.eye(len(free)) + 1e-3 * np.diag(np.diag(Hf))
            xi = np.zeros(6)
            xi[free] = -np.linalg.solve(Hf + damping, g[free])
            turn = float(np.linalg.norm(xi[:3]))
            if turn > MAX_STEP_RAD:
                xi *= MAX_STEP_RAD / turn
            dR = _rodrigues(xi[:3])
            R, t = dR @ R, dR @ (t - c) + c + xi[3:]
            if np.linalg.norm(xi[:3]) < stop[0] and np.linalg.norm(xi[3:]) < stop[1]:
                break
    return _from_rt(R, t)


@dataclass(frozen=True)
class Fit:
    """Quality of a pose: fractions within the inlier distance, inlier RMSE, truncated cost.

    ``cost`` is the mean over the scene points of min(d², τ²) / τ² with d the
    distance to the nearest model point: 0 is perfect, 1 is nothing within τ.
    It ranks hypotheses (deterministic, and more sensitive than the fractions).
    """

    fitness: float
    coverage: float
    rmse_m: float
    cost: float

    @property
    def score(self) -> float:
        return 0.5 * (self.fitness + self.coverage)


def evaluate_fit(
    scene: SceneCloud, model: ModelCloud, template: Template | None, T: Pose, inlier_m: float
) -> Fit:
    """Fitness (template explained), coverage (scene explained), inlier RMSE and cost of ``T``."""
    R, t = _as_rt(T)
    pr, dist_s = _model_pairs(scene.points, model, R, t, inlier_m)
    coverage = len(pr.p) / max(len(scene.points), 1)
    _, r = pr.jacobian()
    rmse = float(np.sqrt(np.mean(r**2))) if len(r) else float("inf")
    cost = float(np.mean(truncated_cost(dist_s, inlier_m)))
    if template is None or len(template) == 0:
        fitness = coverage
    else:
        dist_t, _ = scene.tree.query(template.points @ R.T + t, distance_upper_bound=inlier_m)
        fitness = float(np.mean(np.isfinite(dist_t)))
    return Fit(float(fitness), float(coverage), rmse, cost)


def truncated_cost(dist: np.ndarray, tau: float) -> np.ndarray:
    """min(d, τ)² / τ² per distance (inf counts as τ)."""
    return np.minimum(np.nan_to_num(dist, posinf=tau), tau) ** 2 / tau**2


@dataclass(frozen=True)
class RollProfile:
    """The scene cost with the model turned about its z axis by ``offsets_rad`` (K,).

    ``spread_rad``: the largest |offset| whose cost is within ``margin`` of the
    best — the roll interval the data cannot tell apart (π for a body of
    revolution).
    """

    offsets_rad: np.ndarray
    costs: np.ndarray
    margin: float
    spread_rad: float


def roll_profile(
    scene: SceneCloud,
    model: ModelCloud,
    T: Pose,
    inlier_m: float,
    step_rad: float = float(np.radians(7.5)),
    min_margin: float = 0.004,
) -> RollProfile:
    """Scene → model truncated cost over turns of ``T`` about its own z axis.

    The margin is three standard errors of the mean per-point cost at ``T``
    (at least ``min_margin``): differences below it are noise.
    """
    R, t = _as_rt(T)
    offsets = np.arange(-np.pi, np.pi, step_rad)
    costs = np.empty(len(offsets))
    per_point = None
    for i, a in enumerate(offsets):
        Rz = _rodrigues(R[:, 2] * a)
        _, dist = _model_pairs(scene.points, model, Rz @ R, t, inlier_m)
        c = truncated_cost(dist, inlier_m)
        costs[i] = c.mean()
        if abs(a) < 0.5 * step_rad:
            per_point = c
    assert per_point is not None
    margin = max(min_margin, 3.0 * float(per_point.std()) / np.sqrt(max(len(per_point), 1)))
    best = float(costs.min())
    close = costs <= best + margin
    spread = float(np.abs(offsets[close]).max()) if close.any() else 0.0
    return RollProfile(offsets, costs, margin, spread)


def roll_about_z(T_a: Pose, T_b: Pose) -> float:
    """Signed rotation [rad] about T_a's z axis that best takes T_a's x axis to T_b's."""
    xb = T_a.R.T @ T_b.R[:, 0]
    return float(np.arctan2(xb[1], xb[0]))


def with_roll_of(T_est: Pose, T_ref: Pose) -> Pose:
    """``T_est``'s position and z axis with the roll of ``T_ref`` (the minimal rotation that
    turns T_ref's z axis onto T_est's, applied to T_ref)."""
    za, zb = T_ref.R[:, 2], T_est.R[:, 2]
    axis = np.cross(za, zb)
    s, c = float(np.linalg.norm(axis)), float(np.dot(za, zb))
    rot = Rotation.identity() if s < 1e-12 else Rotation.from_rotvec(axis / s * np.arctan2(s, c))
    return Pose(T_est.position, (rot * T_ref.rotation).as_quat())


def axis_angle_between(T_a: Pose, T_b: Pose) -> float:
    """Angle [rad] between the z axes of two poses."""
    return float(np.arccos(np.clip(np.dot(T_a.R[:, 2], T_b.R[:, 2]), -1.0, 1.0)))


@functools.lru_cache(maxsize=1)
def _quiet_open3d() -> None:
    import open3d as o3d

    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)  # no per-call warnings


def ransac_hypothesis(
    template: Template,
    scene: SceneCloud,
    voxel_m: float = 0.0015,
    iterations: int = 20000,
    seed: int = 0,
) -> Pose | None:
    """FPFH + RANSAC global registration of the template onto the scene (Open3D).

    Returns T_world_obj, or None when RANSAC finds no correspondence set.
    """
    import open3d as o3d

    _quiet_open3d()
    reg = o3d.pipelines.registration

    def prep(points: np.ndarray, normals: np.ndarray
             ) -> tuple[o3d.geometry.PointCloud, o3d.pipelines.registration.Feature]:
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
        pc.normals = o3d.utility.Vector3dVector(normals)
        pc = pc.voxel_down_sample(voxel_m)
        # The binding defaults ``indices`` to every point; Open3D's stub makes it required.
        feat = reg.compute_fpfh_feature(  # type: ignore[call-arg]
            pc, o3d.geometry.KDTreeSearchParamHybrid(radius=5 * voxel_m, max_nn=60)
        )
        return pc, feat

    if len(template) < 10 or len(scene.points) < 10:
        return None
    src, f_src = prep(template.points, template.normals)
    dst, f_dst = prep(scene.points, scene.normals)
    o3d.utility.random.seed(int(seed))
    dist = 2.0 * voxel_m
    result = reg.registration_ransac_based_on_feature_matching(
        src,
        dst,
        f_src,
        f_dst,
        True,
        dist,
        reg.TransformationEstimationPointToPoint(False),
        3,
        [
            reg.CorrespondenceCheckerBasedOnEdgeLength(0.9),
            reg.CorrespondenceCheckerBasedOnDistance(dist),
        ],
        reg.RANSACConvergenceCriteria(iterations, 0.999),
    )
    if len(result.correspondence_set) < 3:
        return None
    M = np.array(result.transformation)
    U, _, Vt = np.linalg.svd(M[:3, :3])
    M[:3, :3] = U @ Vt
    return Pose.from_matrix(M)
