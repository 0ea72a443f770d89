"""Write a :class:`~drawbot.recording.content.RunContent` as a Rerun recording (``.rrd``).

Timelines: ``sim_time`` (a duration, [s]) on everything that changes, and ``tick`` beside it
where a row belongs to a tree tick (poses, snapshots, captures, belief). Entity paths:

* ``world/robot/<link>`` (each link frame, its visual meshes under ``visual_<i>``),
  ``world/robot/tcp``, ``world/table``, ``world/rack``, ``world/pens/<pen>``,
  ``world/target``, ``world/camera`` (``depth``: pinhole and depth images; ``cloud``: each
  capture's points);
* ``belief/pens/<pen>``, ``belief/target`` (``scan/cloud``, ``scan/mesh`` for a scanned
  target), ``belief/in_hand/<pen>``, ``belief/plans/<pen>``, ``belief/transfers``;
* ``truth/pens/<pen>``, ``truth/target``;
* ``ink/<pen>`` (points in the target frame, the ``ink`` entity carrying the target's true
  pose), ``ink/plan/<pen>`` (the plan on the object, as the evaluator compares it);
* ``plots/<pen>/force``, ``…/depth``, ``…/deviation``, ``…/band_low``, ``…/band_high``,
  ``…/events``; ``plots/gripper/opening``; ``events``;
* ``tree/status`` (the unicode render of each snapshot), ``tree/skill``.

Rows are sent as columns (``send_columns``): one ``log`` call costs 0.1-0.4 ms here, a row of
a column a few microseconds. A pose row is kept for an entity only where it moved.
"""

from __future__ import annotations

import uuid
from pathlib import Path
from typing import Any

import numpy as np

from drawbot.recording.content import POSE_PERIOD_S, RunContent, SceneGeometry, SceneRecord

BELIEF_RGB = (255, 140, 0)
TRUTH_RGB = (40, 180, 70)
TRANSFER_RGB = (70, 130, 230)
INK_RADIUS_M = 0.0004
CLOUD_SHOWN_S = 3.0
#: A pose row repeats the previous one when no coordinate moved more than this.
STILL = 1e-6
#: The 3D view's first eye: beside the robot, looking at the rack and at the side of the target that faces the robot, where it draws [m].
EYE_M = (0.15, -0.95, 0.6)
LOOK_AT_M = (0.45, -0.05, 0.12)


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit vertex normals (N, 3), the area-weighted mean of the faces' around each vertex
    (a mesh without normals is drawn unlit, one flat colour)."""
    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces, dtype=np.int64)
    n = np.zeros_like(v)
    cross = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    for k in range(3):
        np.add.at(n, f[:, k], cross)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return (n / np.where(length > 0, length, 1.0)).astype(np.float32)


def _mesh(rr: Any, vertices: np.ndarray, faces: np.ndarray, colour: tuple[float, ...], alpha: int = 255) -> Any:
    return rr.Mesh3D(vertex_positions=vertices, triangle_indices=faces, vertex_normals=vertex_normals(vertices, faces),
                     albedo_factor=[*_rgb(colour), alpha])


def write_recording(content: RunContent, path: Path) -> Path:
    """Write ``content`` to ``path`` (an ``.rrd`` file, replaced); returns ``path``."""
    import rerun as rr

    rec = rr.RecordingStream("drawbot", recording_id=str(uuid.uuid4()), send_properties=False)
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec.save(path, default_blueprint=blueprint(content))
    rec.send_recording_name(content.name)
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    if content.scene is not None:
        _log_scene(rec, content.scene)
    _log_ink(rec, content)
    _log_plots(rec, content)
    _log_tree(rec, content)
    rec.flush()
    rec.disconnect()
    return path


def blueprint(content: RunContent) -> Any:
    """The default layout: the 3D scene, the drawing plots, the tree and the events."""
    import rerun.blueprint as rrb

    pens = sorted({str(r["pen"]) for r in content.samples} | set(content.ink))
    grow = rrb.VisibleTimeRange("sim_time", start=rrb.TimeRangeBoundary.infinite(),
                                end=rrb.TimeRangeBoundary.cursor_relative())
    # a capture's cloud is shown for CLOUD_SHOWN_S after it was taken, not until the next one
    recent = rrb.VisibleTimeRange("sim_time", start=rrb.TimeRangeBoundary.cursor_relative(seconds=-CLOUD_SHOWN_S),
                                  end=rrb.TimeRangeBoundary.cursor_relative())
    # the depth images are shown in their own view: in 3D they would be a second cloud, in false colour
    scene = rrb.Spatial3DView(name="scene", origin="/",
                              contents=["/world/**", "/belief/**", "/truth/**", "/ink/**", "- /world/camera/depth"],
                              overrides={**{f"/ink/{pen}": [grow] for pen in content.ink},
                                         "/world/camera/cloud": [recent]},
                              eye_controls=rrb.EyeControls3D(position=EYE_M, look_target=LOOK_AT_M, eye_up=(0, 0, 1)))
    plots = [rrb.TimeSeriesView(name=f"{pen}: force [N], depth and deviation [mm]", origin=f"/plots/{pen}")
             for pen in pens if any(r["pen"] == pen for r in content.samples)]
    right = rrb.Vertical(rrb.TextDocumentView(name="tree", origin="/tree/status"),
                         rrb.TextLogView(name="events", origin="/events"), row_shares=[3, 2])
    depth = rrb.Spatial2DView(name="depth camera", origin="/world/camera/depth")
    left = rrb.Vertical(scene, rrb.Tabs(*plots, depth), row_shares=[3, 1])
    return rrb.Blueprint(rrb.Horizontal(left, right, column_shares=[3, 1]),
                         rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
                         rrb.TimePanel(state="expanded", timeline="sim_time"))


def _times(rr: Any, t: Any, tick: Any = None) -> list[Any]:
    indexes = [rr.TimeColumn("sim_time", duration=np.asarray(t, dtype=float))]
    if tick is not None:
        indexes.append(rr.TimeColumn("tick", sequence=np.asarray(tick, dtype=np.int64)))
    return indexes


def _moved(rows: np.ndarray) -> np.ndarray:
    """Indices of the rows (N, D) that differ from the row before: the first always."""
    if len(rows) == 0:
        return np.zeros(0, dtype=int)
    step = np.max(np.abs(np.diff(rows.reshape(len(rows), -1), axis=0)), axis=1) if len(rows) > 1 else np.zeros(0)
    return np.concatenate([[0], np.flatnonzero(step > STILL) + 1]).astype(int)


def _send_poses(rec: Any, entity: str, t: np.ndarray, tick: np.ndarray, poses: np.ndarray) -> None:
    import rerun as rr

    keep = _moved(poses)
    if len(keep) == 0:
        return
    rec.send_columns(entity, indexes=_times(rr, t[keep], tick[keep]),
                     columns=rr.Transform3D.columns(translation=poses[keep, :3], quaternion=poses[keep, 3:]))


def _transform(rr: Any, pose: Any, **kwargs: Any) -> Any:
    """A Transform3D of a (7,) pose: position, quaternion (x, y, z, w)."""
    pose = np.asarray(pose, dtype=float)
    return rr.Transform3D(translation=pose[:3], quaternion=rr.Quaternion(xyzw=pose[3:]), **kwargs)


def _rgb(colour: tuple[float, ...]) -> list[int]:
    return [int(round(255 * float(c))) for c in colour[:3]]


def _log_scene(rec: Any, scene: SceneRecord) -> None:
    import rerun as rr

    g, track = scene.geometry, scene.poses.arrays()
    t, tick = track["t"], track["tick"]
    _log_static_bodies(rec, g)
    for i, link in enumerate(scene.poses.link_names):
        _send_poses(rec, f"world/robot/{link}", t, tick, track["links"][:, i])
    _send_poses(rec, "world/robot/tcp", t, tick, track["tcp"])
    rec.log("world/robot/tcp", rr.TransformAxes3D(0.05), static=True)
    if len(t):
        keep = _moved(track["gripper_m"][:, None])
        rec.send_columns("plots/gripper/opening", indexes=_times(rr, t[keep], tick[keep]),
                         columns=rr.Scalars.columns(scalars=track["gripper_m"][keep] * 1e3))
    for i, pen in enumerate(scene.poses.pen_names):
        for root in ("world/pens", "truth/pens"):
            _send_poses(rec, f"{root}/{pen}", t, tick, track["pens"][:, i])
    for entity in ("world/target", "truth/target", "ink"):
        _send_poses(rec, entity, t, tick, track["target"])
    _log_captures(rec, scene)
    _log_belief(rec, scene)


def _pen_marker(rec: Any, entity: str, length: float, rgb: tuple[int, int, int]) -> None:
    """A pose marker: axes and the pen's axis from its tip, in the entity's frame."""
    import rerun as rr

    axis = np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, length]]])
    rec.log(entity, rr.TransformAxes3D(0.03), rr.LineStrips3D(axis, colors=[rgb], radii=0.001), static=True)


def _log_static_bodies(rec: Any, g: SceneGeometry) -> None:
    import rerun as rr

    from drawbot.recording.urdf import load_mesh

    for i, v in enumerate(g.robot):
        entity = f"world/robot/{v.link}/visual_{sum(1 for w in g.robot[:i] if w.link == v.link)}"
        vertices, faces = load_mesh(v.file)
        rec.log(entity, _mesh(rr, vertices, faces, v.colour),
                _transform(rr, v.T_link_visual, scale=v.scale),
                static=True)
    half, centre = g.table_box
    rec.log("world/table", rr.Boxes3D(half_sizes=[half], centers=[centre], colors=[[200, 190, 170]],
                                      fill_mode="solid"), static=True)
    rec.log("world/rack", _transform(rr, g.T_world_rack),
            rr.Boxes3D(half_sizes=g.rack_boxes[:, 0], centers=g.rack_boxes[:, 1],
                                     colors=[_rgb(g.rack_colour)], fill_mode="solid"), static=True)
    for name, mesh in g.pens.items():
        rec.log(f"world/pens/{name}", _mesh(rr, mesh.vertices, mesh.faces, mesh.colour), static=True)
        _pen_marker(rec, f"truth/pens/{name}", g.pen_lengths[name], TRUTH_RGB)
        _pen_marker(rec, f"belief/pens/{name}", g.pen_lengths[name], BELIEF_RGB)
    m = g.target
    rec.log("world/target", _mesh(rr, m.vertices, m.faces, m.colour), static=True)
    rec.log("truth/target", rr.TransformAxes3D(0.08), static=True)
    rec.log("belief/target", rr.TransformAxes3D(0.08), static=True)
    cam = g.camera
    rec.log("world/camera", _transform(rr, cam.T_world_camera),
            static=True)
    from drawbot.recording.content import DEPTH_STRIDE

    s = float(DEPTH_STRIDE)
    rec.log("world/camera/depth", rr.Pinhole(focal_length=[cam.fx / s, cam.fy / s],
                                             principal_point=[cam.cx / s, cam.cy / s],
                                             width=-(-cam.width // DEPTH_STRIDE), height=-(-cam.height // DEPTH_STRIDE),
                                             camera_xyz=rr.ViewCoordinates.RDF, image_plane_distance=0.15),
            static=True)


def _at(rec: Any, t: float, tick: int | None = None) -> None:
    rec.reset_time()
    rec.set_time("sim_time", duration=float(t))
    if tick is not None:
        rec.set_time("tick", sequence=int(tick))


def _log_captures(rec: Any, scene: SceneRecord) -> None:
    import rerun as rr

    T = scene.geometry.camera.T_world_camera
    from scipy.spatial.transform import Rotation

    R = Rotation.from_quat(T[3:]).as_matrix()
    for c in scene.captures:
        _at(rec, c.t, c.tick)
        rec.log("world/camera/depth", rr.DepthImage(c.depth_mm, meter=1000.0))
        cam_pts = (np.asarray(c.points, dtype=float) - T[:3]) @ R  # world -> camera frame
        rec.log("world/camera/cloud", rr.Points3D(cam_pts, colors=c.colours, radii=0.0006))
    rec.reset_time()


def _log_belief(rec: Any, scene: SceneRecord) -> None:
    import rerun as rr

    arrays = scene.belief.arrays
    for item in scene.belief.items:
        _at(rec, item["t"], item["tick"])
        kind = item["kind"]
        if kind == "pen":
            rec.log(f"belief/pens/{item['pen']}", _transform(rr, item["pose"]))
        elif kind == "in_hand":  # drawn from its first estimate on, not at the origin before it
            axis = np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, scene.geometry.pen_lengths[item["pen"]]]]])
            rec.log(f"belief/in_hand/{item['pen']}", _transform(rr, item["pose"]), rr.TransformAxes3D(0.03),
                    rr.LineStrips3D(axis, colors=[BELIEF_RGB], radii=0.001))
        elif kind == "target":
            rec.log("belief/target", _transform(rr, item["pose"]))
            if "cloud" in item:
                rec.log("belief/target/scan/cloud", rr.Points3D(arrays[item["cloud"]], colors=[BELIEF_RGB],
                                                                radii=0.0005))
                rec.log("belief/target/scan/mesh", _mesh(rr, arrays[item["mesh_v"]], arrays[item["mesh_f"]],
                                                         tuple(c / 255 for c in BELIEF_RGB), alpha=160))
        elif kind == "plan":
            rec.log(f"belief/plans/{item['pen']}", rr.LineStrips3D(item["strokes"], colors=[_rgb(item["colour"])],
                                                                   radii=0.0006))
        elif kind == "transfer":
            rec.log("belief/transfers", rr.LineStrips3D([item["path"]], colors=[TRANSFER_RGB], radii=0.001,
                                                        labels=[item["label"]]))
    rec.reset_time()


def ink_batches(times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The ink's batches: (the sim time [s] of each batch, the points in each): points of one
    pose period are shown together, at the period's end."""
    if len(times) == 0:
        return np.zeros(0), np.zeros(0, dtype=int)
    bins = np.ceil(np.asarray(times, dtype=float) / POSE_PERIOD_S - 1e-6).astype(np.int64)
    edges, counts = np.unique(bins, return_counts=True)
    return edges * POSE_PERIOD_S, counts


def _log_ink(rec: Any, content: RunContent) -> None:
    import rerun as rr

    for pen, trace in content.ink.items():
        rgb = _rgb(trace.colour)
        if len(trace.points):
            order = np.argsort(trace.times, kind="stable")
            t, counts = ink_batches(trace.times[order])
            rec.log(f"ink/{pen}", rr.Points3D.from_fields(colors=[rgb], radii=[INK_RADIUS_M]), static=True)
            rec.send_columns(f"ink/{pen}", indexes=_times(rr, t),
                             columns=rr.Points3D.columns(positions=trace.points[order]).partition(counts))
        strokes = content.plan_on_object.get(pen)
        if strokes:
            rec.log(f"ink/plan/{pen}", rr.LineStrips3D(strokes, colors=[[*rgb, 90]], radii=0.0003), static=True)


_SERIES = (("force", "force_n"), ("depth", "depth_mm"), ("deviation", "dev_mm"))


def _log_plots(rec: Any, content: RunContent) -> None:
    import rerun as rr

    for pen in sorted({str(r["pen"]) for r in content.samples}):
        rows = [r for r in content.samples if r["pen"] == pen]
        t = [r["t"] for r in rows]
        for name, key in _SERIES:
            rec.send_columns(f"plots/{pen}/{name}", indexes=_times(rr, t),
                             columns=rr.Scalars.columns(scalars=[float(r.get(key) or 0.0) for r in rows]))
    for pen in sorted({str(e["pen"]) for e in content.events if e["kind"] == "contact"}):
        contacts = [e for e in content.events if e["kind"] == "contact" and e["pen"] == pen]
        t = [x for e in contacts for x in (e["t_start"], e["t_end"])]
        for name, sign in (("band_low", -1.0), ("band_high", 1.0)):
            values = [e["target_n"] + sign * e["band_n"] for e in contacts for _ in range(2)]
            rec.send_columns(f"plots/{pen}/{name}", indexes=_times(rr, t), columns=rr.Scalars.columns(scalars=values))
    events = sorted(content.events, key=lambda e: e["sim_time"])
    if events:
        rec.send_columns("events", indexes=_times(rr, [e["sim_time"] for e in events]),
                         columns=rr.TextLog.columns(text=[event_text(e) for e in events],
                                                    level=["WARN" if e.get("reason") else "INFO" for e in events]))
    for pen in sorted({str(e["pen"]) for e in events if e.get("pen") and e.get("reason")}):
        own = [e for e in events if e.get("pen") == pen and e.get("reason")]
        rec.send_columns(f"plots/{pen}/events", indexes=_times(rr, [e["sim_time"] for e in own]),
                         columns=rr.TextLog.columns(text=[event_text(e) for e in own], level=["WARN"] * len(own)))


def event_text(event: dict[str, Any]) -> str:
    """One line for an event: its kind, pen, stroke and index when it has them, and its reason."""
    where = ", ".join(f"{k} {event[k]}" for k in ("pen", "grasp", "stroke", "index") if k in event)
    reason = event.get("reason") or event.get("describe") or ""
    return f"{event['kind']}" + (f" ({where})" if where else "") + (f": {reason}" if reason else "")


def _log_tree(rec: Any, content: RunContent) -> None:
    import rerun as rr

    snaps = content.snapshots
    if not snaps:
        return
    indexes = _times(rr, [s.sim_time for s in snaps], [s.tick for s in snaps])
    rec.send_columns("tree/status", indexes=indexes,
                     columns=rr.TextDocument.columns(text=[s.text for s in snaps],
                                                     media_type=["text/plain"] * len(snaps)))
    rec.send_columns("tree/skill", indexes=indexes,
                     columns=rr.TextLog.columns(text=[f"{s.skill}: {s.feedback}" if s.feedback else s.skill
                                                      for s in snaps], level=["INFO"] * len(snaps)))
