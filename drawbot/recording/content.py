"""What a recording shows, as plain values: the scene's geometry, its poses over sim time,
the camera's captures, what the belief held when, and the run's own records (tree snapshots,
drawing samples, events, ink, the plan on the object).

The scene part (:class:`SceneRecord`) is what a run folder does not otherwise hold; a run
recorded with ``--rerun`` keeps it in ``scene.npz`` beside its other files, so the same
recording can be made again from the folder (:mod:`drawbot.recording.folder`).

Poses are 7-vectors: position [m] then quaternion (x, y, z, w), as in :class:`drawbot.geometry.Pose`.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

#: The file of a run folder that holds a :class:`SceneRecord`.
SCENE_FILE = "scene.npz"
#: Poses are sampled every this many seconds of sim time while anything moves (20 Hz).
POSE_PERIOD_S = 0.05
#: A capture's cloud is thinned to at most this many points, its depth image by this stride.
CLOUD_MAX_POINTS = 30_000
DEPTH_STRIDE = 2


def pose7(position: npt.ArrayLike, quaternion: npt.ArrayLike) -> np.ndarray:
    """A pose as one (7,) array: position [m], quaternion (x, y, z, w)."""
    return np.concatenate([np.asarray(position, dtype=float).reshape(3),
                           np.asarray(quaternion, dtype=float).reshape(4)])


@dataclass(frozen=True)
class MeshPart:
    """A coloured triangle mesh in its body's frame: ``vertices`` (N, 3) [m], ``faces`` (M, 3)."""

    vertices: np.ndarray
    faces: np.ndarray
    colour: tuple[float, ...]


@dataclass(frozen=True)
class RobotVisual:
    """One visual mesh of a robot link: the mesh file, its pose in the link frame (7,), its
    scale (3,) and colour (RGBA in [0, 1])."""

    link: str
    file: str
    T_link_visual: np.ndarray
    scale: tuple[float, float, float]
    colour: tuple[float, ...]


@dataclass(frozen=True)
class CameraModel:
    """The depth camera: its calibrated optical-frame pose (7,) and pinhole intrinsics [px]."""

    T_world_camera: np.ndarray
    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int


@dataclass(frozen=True)
class SceneGeometry:
    """The bodies as they are drawn: robot link visuals, pens (pen frame), target (object
    frame), rack boxes (half sizes and centres (K, 3) [m], rack frame, at ``T_world_rack``) and the
    table's (world frame), the camera."""

    robot: tuple[RobotVisual, ...]
    pens: dict[str, MeshPart]
    pen_lengths: dict[str, float]
    target: MeshPart
    rack_boxes: np.ndarray  # (K, 2, 3): half sizes, centres, rack frame
    rack_colour: tuple[float, ...]
    T_world_rack: np.ndarray
    table_box: np.ndarray  # (2, 3)
    camera: CameraModel


@dataclass
class PoseTrack:
    """Poses over sim time, one row per sample: ``t`` (N,) [s], ``tick`` (N,), the robot's
    link frames ``links`` (N, L, 7), the gripper opening ``gripper_m`` (N,) [m] (both fingers),
    the TCP ``tcp`` (N, 7), the pens' true poses ``pens`` (N, P, 7) and the target's ``target`` (N, 7)."""

    link_names: list[str]
    pen_names: list[str]
    t: list[float] = field(default_factory=list)
    tick: list[int] = field(default_factory=list)
    links: list[npt.ArrayLike] = field(default_factory=list)
    gripper_m: list[float] = field(default_factory=list)
    tcp: list[npt.ArrayLike] = field(default_factory=list)
    pens: list[npt.ArrayLike] = field(default_factory=list)
    target: list[npt.ArrayLike] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.t)

    def append(self, t: float, tick: int, links: npt.ArrayLike, gripper_m: float, tcp: npt.ArrayLike,
               pens: npt.ArrayLike, target: npt.ArrayLike) -> None:
        self.t.append(float(t))
        self.tick.append(int(tick))
        self.links.append(links)
        self.gripper_m.append(float(gripper_m))
        self.tcp.append(tcp)
        self.pens.append(pens)
        self.target.append(target)

    def arrays(self) -> dict[str, np.ndarray]:
        n, L, P = len(self.t), len(self.link_names), len(self.pen_names)
        return {"t": np.asarray(self.t, dtype=float), "tick": np.asarray(self.tick, dtype=np.int64),
                "links": np.asarray(self.links, dtype=float).reshape(n, L, 7),
                "gripper_m": np.asarray(self.gripper_m, dtype=float),
                "tcp": np.asarray(self.tcp, dtype=float).reshape(n, 7),
                "pens": np.asarray(self.pens, dtype=float).reshape(n, P, 7),
                "target": np.asarray(self.target, dtype=float).reshape(n, 7)}


@dataclass(frozen=True)
class Capture:
    """One look of the depth camera at sim time ``t``: the depth image [mm] (uint16, 0 where
    nothing was seen, every ``DEPTH_STRIDE``-th pixel) and the world-frame cloud, thinned."""

    t: float
    tick: int
    depth_mm: np.ndarray
    points: np.ndarray  # (M, 3) float32, world frame [m]
    colours: np.ndarray  # (M, 3) uint8


def thin_capture(t: float, tick: int, depth_m: np.ndarray, points: np.ndarray,
                 colours: np.ndarray, seed: int = 0) -> Capture:
    """A :class:`Capture` of a full depth image (H, W) [m] (inf where empty) and cloud (N, 3):
    the image every ``DEPTH_STRIDE`` pixels in mm, at most ``CLOUD_MAX_POINTS`` points (a
    seeded choice, so a run's recording is the same every time)."""
    d = np.asarray(depth_m, dtype=float)[::DEPTH_STRIDE, ::DEPTH_STRIDE]
    mm = np.where(np.isfinite(d), np.clip(d * 1e3, 0, 65535), 0).astype(np.uint16)
    pts = np.asarray(points, dtype=float)
    if len(pts) > CLOUD_MAX_POINTS:
        keep = np.sort(np.random.default_rng(seed).choice(len(pts), CLOUD_MAX_POINTS, replace=False))
        pts, colours = pts[keep], np.asarray(colours)[keep]
    rgb = np.clip(np.asarray(colours, dtype=float) * 255.0, 0, 255).astype(np.uint8).reshape(-1, 3)
    return Capture(float(t), int(tick), mm, pts.astype(np.float32), rgb)


@dataclass
class BeliefRecord:
    """What the robot believed, as it changed: each item is a dict with ``t`` [s], ``tick``,
    ``kind`` and its data (plain lists, JSON-ready):

    * ``pen``: ``pen``, ``pose`` (7,) -- a pen where perception put it;
    * ``target``: ``pose`` (7,) and, for a scanned target, ``cloud`` (its points' index in
      :attr:`arrays`), ``mesh`` (the reconstruction's vertices and faces indices);
    * ``in_hand``: ``pen``, ``pose`` (7,) -- the in-hand estimate, in the world at that time;
    * ``plan``: ``pen``, ``colour``, ``strokes`` (lists of (K, 3) [m], world frame);
    * ``transfer``: ``label``, ``path`` ((K, 3) [m], the TCP along the planned motion).

    Large arrays live in ``arrays`` (name -> array), referred to by name from the items.
    """

    items: list[dict[str, Any]] = field(default_factory=list)
    arrays: dict[str, np.ndarray] = field(default_factory=dict)

    def add(self, t: float, tick: int, kind: str, **data: Any) -> None:
        self.items.append({"t": float(t), "tick": int(tick), "kind": kind, **data})

    def add_array(self, values: npt.ArrayLike, dtype: Any = np.float32) -> str:
        name = f"a{len(self.arrays)}"
        self.arrays[name] = np.asarray(values, dtype=dtype)
        return name


@dataclass
class SceneRecord:
    """What a recording needs beyond a run folder's usual files (see the module docstring)."""

    geometry: SceneGeometry
    poses: PoseTrack
    captures: list[Capture] = field(default_factory=list)
    belief: BeliefRecord = field(default_factory=BeliefRecord)

    def save(self, path: Path) -> Path:
        """Write this record as one compressed ``.npz`` (arrays, plus a JSON header)."""
        arrays: dict[str, np.ndarray] = {}
        g = self.geometry
        header: dict[str, Any] = {
            "robot": [{"link": v.link, "file": v.file, "T_link_visual": v.T_link_visual.tolist(),
                       "scale": list(v.scale), "colour": list(v.colour)} for v in g.robot],
            "pens": {name: {"colour": list(m.colour), "length": g.pen_lengths[name]} for name, m in g.pens.items()},
            "target_colour": list(g.target.colour), "rack_colour": list(g.rack_colour),
            "T_world_rack": g.T_world_rack.tolist(),
            "camera": {**{k: getattr(g.camera, k) for k in ("fx", "fy", "cx", "cy", "width", "height")},
                       "T_world_camera": g.camera.T_world_camera.tolist()},
            "link_names": self.poses.link_names, "pen_names": self.poses.pen_names,
            "captures": [{"t": c.t, "tick": c.tick} for c in self.captures],
            "belief": self.belief.items,
        }
        for name, m in g.pens.items():
            arrays[f"pen_{name}_v"], arrays[f"pen_{name}_f"] = m.vertices, m.faces
        arrays["target_v"], arrays["target_f"] = g.target.vertices, g.target.faces
        arrays["rack_boxes"], arrays["table_box"] = g.rack_boxes, g.table_box
        arrays.update({f"pose_{k}": v for k, v in self.poses.arrays().items()})
        for i, c in enumerate(self.captures):
            arrays[f"cap{i}_depth"], arrays[f"cap{i}_points"], arrays[f"cap{i}_colours"] = \
                c.depth_mm, c.points, c.colours
        arrays.update({f"belief_{k}": v for k, v in self.belief.arrays.items()})
        arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
        # np.savez_compressed's zlib level 6 took 3.4 s for multi_pen's 12 MB; level 1 a fifth of that
        with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1) as archive:
            for name, value in arrays.items():
                with archive.open(f"{name}.npy", "w", force_zip64=True) as fh:
                    np.lib.format.write_array(fh, np.asanyarray(value), allow_pickle=False)
        return path

    @staticmethod
    def load(path: Path) -> SceneRecord:
        """Read a record written by :meth:`save`."""
        with np.load(path) as z:
            a = {k: z[k] for k in z.files}
        h = json.loads(a.pop("header").tobytes().decode())
        robot = tuple(RobotVisual(r["link"], r["file"], np.asarray(r["T_link_visual"]), tuple(r["scale"]),
                                  tuple(r["colour"])) for r in h["robot"])
        pens = {name: MeshPart(a[f"pen_{name}_v"], a[f"pen_{name}_f"], tuple(p["colour"]))
                for name, p in h["pens"].items()}
        cam = h["camera"]
        geometry = SceneGeometry(
            robot=robot, pens=pens, pen_lengths={name: p["length"] for name, p in h["pens"].items()},
            target=MeshPart(a["target_v"], a["target_f"], tuple(h["target_colour"])),
            rack_boxes=a["rack_boxes"], rack_colour=tuple(h["rack_colour"]), T_world_rack=np.asarray(h["T_world_rack"]),
            table_box=a["table_box"],
            camera=CameraModel(np.asarray(cam["T_world_camera"]), cam["fx"], cam["fy"], cam["cx"], cam["cy"],
                               cam["width"], cam["height"]))
        track = PoseTrack(h["link_names"], h["pen_names"])
        for i in range(len(a["pose_t"])):
            track.append(a["pose_t"][i], a["pose_tick"][i], a["pose_links"][i], a["pose_gripper_m"][i],
                         a["pose_tcp"][i], a["pose_pens"][i], a["pose_target"][i])
        captures = [Capture(c["t"], c["tick"], a[f"cap{i}_depth"], a[f"cap{i}_points"], a[f"cap{i}_colours"])
                    for i, c in enumerate(h["captures"])]
        belief = BeliefRecord(h["belief"], {k[len("belief_"):]: v for k, v in a.items() if k.startswith("belief_")})
        return SceneRecord(geometry, track, captures, belief)


@dataclass(frozen=True)
class Snapshot:
    """One tree snapshot: tick, sim time [s], the unicode render, the running skill and its feedback."""

    tick: int
    sim_time: float
    text: str
    skill: str
    feedback: str


@dataclass(frozen=True)
class InkTrace:
    """One pen's ink: its colour (RGBA in [0, 1]), points (N, 3) [m] in the target frame, times (N,) [s]."""

    colour: tuple[float, ...]
    points: np.ndarray
    times: np.ndarray


@dataclass
class RunContent:
    """Everything a recording of one run shows. ``plan_on_object``: per pen, the planned strokes
    in the target frame [m] (as ``plan.json`` has them); ``scene`` is None for a run folder
    recorded without ``--rerun`` (then there are no poses, captures or belief)."""

    name: str
    sim_time_s: float
    snapshots: list[Snapshot]
    samples: list[dict[str, Any]]
    events: list[dict[str, Any]]
    ink: dict[str, InkTrace]
    plan_on_object: dict[str, list[np.ndarray]]
    scene: SceneRecord | None = None
