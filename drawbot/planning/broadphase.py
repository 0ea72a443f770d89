"""A batched, conservative collision broad phase for a serial arm modelled by spheres.

Many configurations at once, in numpy: forward kinematics places the arm's
spheres (:class:`~drawbot.planning.collision_model.ArmSpheres`), which are
tested against static obstacles (a floor half-space, boxes, cylinders, balls)
and against each other for the sphere groups that may collide; link pairs that
sit too close for spheres are tested by a
:class:`~drawbot.planning.collision_model.PairTable`. A configuration is
*certainly clear* when every tested pair is apart. The spheres enclose the real
links and the obstacles enclose the real bodies, so "clear" implies the exact
check passes; "not clear" only means "ask the exact check".

Each test runs coarse first, one bounding sphere per group against each
obstacle (or group) for every configuration; only the (configuration, pair)
entries whose bounds meet are then tested sphere by sphere. Lengths in m,
world frame.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from drawbot.planning.collision_model import ArmSpheres, Obstacles, PairTable, group_bounds, reach_m
from drawbot.planning.kinematics import SerialChain

#: Configurations per numpy pass: small enough that the temporaries stay in cache.
CHUNK = 512
#: Added to every required distance [m]: float rounding and nothing else.
EPS_M = 1e-6

#: A clearance rule: (sphere group, obstacle tag or other group) -> extra distance [m] to keep,
#: or None when the pair is not tested at all.
Clearance = Callable[[str, str], "float | None"]


@dataclass(frozen=True, eq=False)
class _Tests:
    """Tests of one kind (floor, ball, cyl, box, self): sphere ``s`` (P,) apart from obstacle
    or sphere ``k`` (P,) by more than ``need`` (P,) [m]. ``prm`` (m, P) the obstacle's numbers
    (ball: centre; cyl: centre, axis, radius, half length; box: R^T row-major, R^T t, half extents)."""

    kind: str
    s: np.ndarray
    k: np.ndarray
    need: np.ndarray
    prm: np.ndarray


def _obstacle_params(kind: str, o: Obstacles, k: np.ndarray) -> np.ndarray:
    if kind == "ball":
        return np.ascontiguousarray(o.ball_centres[k].T)
    if kind == "cyl":
        T = o.cyl_T[k]
        return np.vstack([T[:, :3, 3].T, T[:, :3, 2].T, o.cyl_radius[k][None], o.cyl_half[k][None]])
    if kind == "box":
        T = o.box_T[k]
        Rt = np.transpose(T[:, :3, :3], (0, 2, 1))
        return np.vstack([Rt.reshape(-1, 9).T, np.einsum("pij,pj->ip", Rt, T[:, :3, 3]), o.box_half[k].T])
    return np.zeros((0, len(k)))


def _apart(kind: str, X: np.ndarray, Y: np.ndarray | None, prm: np.ndarray, need: np.ndarray) -> np.ndarray:
    """Whether points ``X`` (3, ...) clear their obstacles (``prm`` (m, ...)) or the points ``Y``
    (self tests) by more than ``need`` (...)."""
    if kind == "floor":
        return np.asarray(X[2] > need)
    need2 = need * need
    if kind == "self":
        d = X - Y
        d *= d
        return np.asarray(d.sum(axis=0) > need2)
    if kind == "ball":
        d = X - prm
        d *= d
        return np.asarray(d.sum(axis=0) > need2)
    if kind == "cyl":
        d = X - prm[0:3]
        axial = d[0] * prm[3] + d[1] * prm[4] + d[2] * prm[5]
        d *= d
        radial = np.sqrt(np.maximum(d.sum(axis=0) - axial * axial, 0.0)) - prm[6]
        np.maximum(radial, 0.0, out=radial)
        along = np.maximum(np.abs(axial) - prm[7], 0.0)
        return np.asarray(radial * radial + along * along > need2)
    gap2 = np.zeros(X.shape[1:])
    for i in range(3):
        L = X[0] * prm[3 * i] + X[1] * prm[3 * i + 1] + X[2] * prm[3 * i + 2] - prm[9 + i]
        np.abs(L, out=L)
        L -= prm[12 + i]
        np.maximum(L, 0.0, out=L)
        gap2 += L * L
    return np.asarray(gap2 > need2)


class _Level:
    """Coarse tests (``top``: group bounds against obstacle bounds, or against each other) and
    the fine sphere tests each one stands for. Fine tests are grouped in ``buckets`` of one
    fine set (kind) and one count per coarse test: (fine set, coarse ids (C,), members (C, m))."""

    def __init__(self, top: _Tests, fines: list[_Tests], owner: list[tuple[int, np.ndarray]]) -> None:
        self.top, self.fines = top, fines
        self.bucket = np.empty(len(owner), dtype=int)
        self.row = np.empty(len(owner), dtype=int)
        self.buckets: list[tuple[int, np.ndarray]] = []
        width = [max(4, 1 << (len(m) - 1).bit_length()) for _, m in owner]  # padded: fewer tables
        keys = sorted({(f, w) for (f, _), w in zip(owner, width, strict=True)})
        for n, (f, w) in enumerate(keys):
            ids = [c for c, (fc, _) in enumerate(owner) if fc == f and width[c] == w]
            self.bucket[ids], self.row[ids] = n, np.arange(len(ids))
            self.buckets.append((f, np.array([np.resize(owner[c][1], w) for c in ids])))

    def ok(self, Wb: np.ndarray, W: np.ndarray, ok: np.ndarray) -> None:
        """Clear ``ok`` (B,) where some pair of this level may touch."""
        t = self.top
        near = ~_apart(t.kind, Wb[:, t.s], Wb[:, t.k] if t.kind == "self" else None,
                       t.prm[:, :, None], t.need[:, None])  # (P1, B)
        h, b = np.nonzero(near & ok[None])
        if len(h) == 0:
            return
        which = self.bucket[h]
        order = np.argsort(which, kind="stable")
        h, b, which = h[order], b[order], which[order]
        present, starts = np.unique(which, return_index=True)
        for n, lo, hi in zip(present.tolist(), starts.tolist(), starts[1:].tolist() + [len(h)], strict=True):
            fi, members = self.buckets[n]
            sel = slice(lo, hi)
            bs = b[sel]
            f = self.fines[fi]
            idx = members[self.row[h[sel]]]  # (E, m)
            X = W[:, f.s[idx], bs[:, None]]
            Y = W[:, f.k[idx], bs[:, None]] if f.kind == "self" else None
            apart = _apart(f.kind, X, Y, f.prm[:, idx], f.need[idx])
            ok[bs[~apart.all(axis=1)]] = False


class _TableSet:
    """Every :class:`PairTable` looked up at once: each grid is padded by one node of -inf all
    round (indices off the grid clip onto it: not clear), one-joint tables get a dummy joint."""

    def __init__(self, tables: Sequence[PairTable], dof: int) -> None:
        self.n = len(tables)
        if any(len(t.joints) not in (1, 2) for t in tables):
            raise ValueError("pair tables span one or two joints")
        self.A = np.zeros((dof, 2 * self.n))  # q -> grid coordinates, two columns per table
        self.c = np.zeros(2 * self.n)
        self.hi = np.zeros(2 * self.n)
        self.W = np.zeros((2 * self.n, self.n), dtype=np.int64)
        self.offset = np.zeros(self.n, dtype=np.int64)
        grids, size = [], 0
        for t, table in enumerate(tables):
            bound = table.bound if table.bound.ndim == 2 else table.bound[:, None]
            padded = np.pad(bound, 1, constant_values=-np.inf)
            for d, (j, lo, st) in enumerate(zip(table.joints, table.lower, table.step, strict=True)):
                self.A[j, 2 * t + d], self.c[2 * t + d] = 1.0 / st, 1.0 - lo / st
            if table.bound.ndim == 1:
                self.c[2 * t + 1] = 1.0
            self.hi[2 * t:2 * t + 2] = np.array(padded.shape) - 1
            self.W[2 * t, t], self.W[2 * t + 1, t] = padded.shape[1], 1
            self.offset[t] = size
            size += padded.size
            grids.append(padded.ravel())
        self.flat = np.concatenate(grids) if grids else np.zeros(0)

    def clear(self, Q: np.ndarray) -> np.ndarray:
        if self.n == 0:
            return np.ones(len(Q), dtype=bool)
        idx = np.clip(np.rint(Q @ self.A + self.c), 0.0, self.hi).astype(np.int64)
        return np.asarray(np.all(self.flat[idx @ self.W + self.offset] > 0.0, axis=1))


def _grouped(rows: Sequence[tuple], key: Callable[[tuple], tuple]) -> dict[tuple, np.ndarray]:
    """Row indices by ``key(row)``."""
    out: dict[tuple, list[int]] = {}
    for n, row in enumerate(rows):
        out.setdefault(key(row), []).append(n)
    return {k: np.array(v) for k, v in out.items()}


def _obstacle_balls(o: Obstacles) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Bounding balls (centres (K, 3), radii (K,)) of the obstacles of each kind."""
    return {"ball": (o.ball_centres, o.ball_radii),
            "cyl": (o.cyl_T[:, :3, 3], np.hypot(o.cyl_radius, o.cyl_half)),
            "box": (o.box_T[:, :3, 3], np.linalg.norm(o.box_half, axis=1))}


class BroadPhase:
    """``clear(Q)``: which configurations are certainly collision-free (see the module docstring).

    self_pairs: the sphere-group pairs tested against each other by their spheres;
    tables: group pairs tested by a :class:`PairTable` instead; clearance: which
    (group, obstacle tag) pairs are tested and with what extra distance. Dropped once,
    here: obstacle pairs no sphere of the group can reach (measured from the arm's first
    joint), and pairs of groups on one frame whose spheres are apart (they never move).
    """

    def __init__(self, chain: SerialChain, spheres: ArmSpheres, obstacles: Obstacles,
                 self_pairs: Sequence[tuple[str, str]], clearance: Clearance,
                 tables: Sequence[PairTable] = ()) -> None:
        self.chain, self.spheres, self.obstacles = chain, spheres, obstacles
        self.bounds = group_bounds(spheres)
        self._both = ArmSpheres(np.vstack([spheres.centres, self.bounds.centres]),
                                np.concatenate([spheres.radii, self.bounds.radii]),
                                np.concatenate([spheres.frame, self.bounds.frame]),
                                np.concatenate([spheres.group, self.bounds.group]), spheres.groups)
        self.tables = tuple(tables)
        self._tables = _TableSet(tables, chain.dof)
        self._levels: list[_Level] = []
        reach = reach_m(chain, spheres) + spheres.radii
        d_box, d_cyl, d_ball = obstacles.distance_from(chain.link_frames(np.zeros((1, chain.dof)))[0, 0, :3, 3])
        rows: dict[str, list[tuple[int, int, int, float]]] = {}
        for kind, tags, dist in (("ball", obstacles.ball_tags, d_ball), ("cyl", obstacles.cyl_tags, d_cyl),
                                 ("box", obstacles.box_tags, d_box)):
            rows[kind] = [(s, int(spheres.group[s]), k, e) for s in range(len(spheres.radii))
                          for k, tag in enumerate(tags)
                          if (e := clearance(spheres.groups[spheres.group[s]], tag)) is not None
                          and dist[k] <= reach[s] + e]
        self._add_pairs(rows, {frozenset(pr) for pr in self_pairs})
        if obstacles.floor_z is not None:
            self._add_floor(clearance)

    def _add_pairs(self, rows: dict[str, list[tuple[int, int, int, float]]], wanted: set[frozenset[str]]) -> None:
        """One level for obstacle and self pairs: coarse tests are ball against ball, a group's
        bound against an obstacle's bounding ball (points ``G + k`` of :attr:`_static`) or
        against another group's bound."""
        o, r, R = self.obstacles, self.spheres.radii, self.bounds.radii
        G = len(R)
        balls = _obstacle_balls(o)
        fines: list[_Tests] = []
        owner: list[tuple[int, np.ndarray]] = []
        top: list[tuple[int, int, float]] = []
        static: list[np.ndarray] = []
        for kind, kr in rows.items():
            if not kr:
                continue
            extra = o.ball_radii if kind == "ball" else np.zeros(len(balls[kind][1]))
            ks = np.array([x[2] for x in kr])
            fines.append(_Tests(kind, np.array([x[0] for x in kr]), ks,
                                np.array([r[s] + e + extra[k] + EPS_M for s, _, k, e in kr]),
                                _obstacle_params(kind, o, ks)))
            for (g, k, e), members in sorted(_grouped(kr, lambda x: x[1:]).items()):
                owner.append((len(fines) - 1, members))
                top.append((g, G + len(static), R[g] + e + balls[kind][1][k] + EPS_M))
                static.append(balls[kind][0][k])
        self_rows = self._self_rows(wanted)
        if self_rows:
            fines.append(_Tests("self", np.array([x[0] for x in self_rows]), np.array([x[1] for x in self_rows]),
                                np.array([r[i] + r[j] + EPS_M for i, j, _, _ in self_rows]),
                                np.zeros((0, len(self_rows)))))
            for (a, b), members in sorted(_grouped(self_rows, lambda x: x[2:]).items()):
                owner.append((len(fines) - 1, members))
                top.append((a, b, R[a] + R[b] + EPS_M))
        self._static = np.array(static).reshape(-1, 3).T
        if top:
            self._levels.append(_Level(_Tests("self", np.array([t[0] for t in top]), np.array([t[1] for t in top]),
                                              np.array([t[2] for t in top]), np.zeros((0, len(top)))), fines, owner))

    def _add_floor(self, clearance: Clearance) -> None:
        o, sp = self.obstacles, self.spheres
        z = o.floor_z or 0.0
        kr = [(s, int(sp.group[s]), e) for s in range(len(sp.radii))
              if (e := clearance(sp.groups[sp.group[s]], o.floor_tag)) is not None]
        if not kr:
            return
        fine = _Tests("floor", np.array([x[0] for x in kr]), np.zeros(len(kr), dtype=int),
                      np.array([sp.radii[s] + e + z + EPS_M for s, _, e in kr]), np.zeros((0, len(kr))))
        coarse = sorted({(g, e) for _, g, e in kr})
        by = _grouped(kr, lambda x: x[1:])
        owner = [(0, by[c]) for c in coarse]
        top = _Tests("floor", np.array([g for g, _ in coarse]), np.zeros(len(coarse), dtype=int),
                     np.array([self.bounds.radii[g] + e + z + EPS_M for g, e in coarse]), np.zeros((0, len(coarse))))
        self._levels.insert(0, _Level(top, [fine], owner))

    def _self_rows(self, wanted: set[frozenset[str]]) -> list[tuple[int, int, int, int]]:
        """Sphere pairs (i, j, group a, group b) of the wanted group pairs; rigidly joined
        groups (one frame) whose spheres are apart now are apart always and left out."""
        sp, names = self.spheres, self.spheres.groups
        G = len(names)
        want = np.array([[a != b and frozenset((names[a], names[b])) in wanted for b in range(G)] for a in range(G)])
        ii, jj = np.triu_indices(len(sp.radii), 1)
        ga, gb = sp.group[ii], sp.group[jj]
        keep = want[ga, gb]
        gap = np.linalg.norm(sp.centres[ii] - sp.centres[jj], axis=1) - sp.radii[ii] - sp.radii[jj]
        for a, b in zip(*np.nonzero(np.triu(want | want.T)), strict=True):
            if self.bounds.frame[a] == self.bounds.frame[b]:
                pair = ((ga == a) & (gb == b)) | ((ga == b) & (gb == a))
                if np.all(gap[pair & keep] > EPS_M):
                    keep &= ~pair
        return [(int(i), int(j), int(min(x, y)), int(max(x, y)))
                for i, j, x, y in zip(ii[keep], jj[keep], ga[keep], gb[keep], strict=True)]

    @property
    def n_pairs(self) -> int:
        """Sphere pairs tested per configuration when every coarse test meets (the most work)."""
        return int(sum(len(f.s) for level in self._levels for f in level.fines))

    def clear(self, Q: npt.ArrayLike) -> np.ndarray:
        """(B,) True where configuration ``Q`` (B, n) [rad] is certainly collision-free."""
        Qa = np.asarray(Q, dtype=float)
        if Qa.ndim != 2 or Qa.shape[1] != self.chain.dof:
            raise ValueError(f"Q must have shape (B, {self.chain.dof}), got {Qa.shape}")
        out = np.empty(len(Qa), dtype=bool)
        for a in range(0, len(Qa), CHUNK):
            out[a:a + CHUNK] = self._clear_chunk(Qa[a:a + CHUNK])
        return out

    def _clear_chunk(self, Q: np.ndarray) -> np.ndarray:
        S = len(self.spheres.radii)
        both = self._both.world_centres(self.chain.link_frames(Q))
        W = both[:, :S]
        Wb = np.concatenate([both[:, S:], np.broadcast_to(self._static[:, :, None], self._static.shape + (len(Q),))],
                            axis=1)
        ok = self._tables.clear(Q)
        for level in self._levels:
            if ok.any():
                level.ok(Wb, W, ok)
        return ok
