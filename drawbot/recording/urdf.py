"""A URDF's visual meshes: per link, each ``<visual>``'s mesh file, origin, scale and colour.

Only what a recording draws is read: ``<mesh>`` geometry (``package://`` names resolve against
the URDF's own folder, where pybullet_data keeps the Panda's meshes), ``<origin xyz rpy>`` and
the material's ``<color rgba>`` (materials named once and reused by name, as xacro writes them).
"""

from __future__ import annotations

import functools
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from drawbot.recording.content import RobotVisual, pose7

#: URDF colours are lightened white; drawn a shade darker so the links keep their edges.
SHADE = 0.85


def _floats(text: str | None, n: int, default: float) -> list[float]:
    values = [float(v) for v in (text or "").split()]
    return values if len(values) == n else [default] * n


def urdf_visuals(urdf: Path) -> tuple[RobotVisual, ...]:
    """The mesh visuals of every link of ``urdf``, in file order."""
    root = ET.parse(urdf).getroot()
    colours = {m.get("name"): _floats(c.get("rgba"), 4, 1.0)
               for m in root.iter("material") if (c := m.find("color")) is not None}
    out = []
    for link in root.iter("link"):
        for visual in link.findall("visual"):
            mesh = visual.find("geometry/mesh")
            if mesh is None:
                continue
            name = mesh.get("filename", "")
            file = urdf.parent / name.removeprefix("package://")
            origin = visual.find("origin")
            xyz = _floats(origin.get("xyz") if origin is not None else None, 3, 0.0)
            rpy = _floats(origin.get("rpy") if origin is not None else None, 3, 0.0)
            material = visual.find("material")
            rgba = colours.get(material.get("name") if material is not None else None, [1.0] * 4)
            colour = (SHADE * rgba[0], SHADE * rgba[1], SHADE * rgba[2], rgba[3])
            scale = _floats(mesh.get("scale"), 3, 1.0)
            out.append(RobotVisual(str(link.get("name")), str(file),
                                   pose7(xyz, Rotation.from_euler("xyz", rpy).as_quat()),
                                   (scale[0], scale[1], scale[2]), colour))
    return tuple(out)


_VERTEX = re.compile(rb"^v[ \t]+(\S+)[ \t]+(\S+)[ \t]+(\S+)", re.M)
_FACE = re.compile(rb"^f[ \t]+(.*?)[ \t]*\r?$", re.M)
_AFTER_SLASH = re.compile(rb"/\S*")


@functools.lru_cache(maxsize=32)
def load_mesh(file: str) -> tuple[np.ndarray, np.ndarray]:
    """An OBJ file's vertices (N, 3) float32 and faces (M, 3) uint32, all its groups merged,
    polygons as triangle fans (``v`` and ``f`` lines only: a recording draws no materials).
    Read with regular expressions: trimesh took 0.5 s per Panda link, this about 0.05 s."""
    data = Path(file).read_bytes()
    v = np.fromstring(b" ".join(x for row in _VERTEX.findall(data) for x in row).decode(), dtype=np.float32,
                      sep=" ").reshape(-1, 3)
    lines = _FACE.findall(data)
    corners = np.fromstring(_AFTER_SLASH.sub(b"", b" ".join(lines)).decode(), dtype=np.int64, sep=" ")
    if len(corners) == 3 * len(lines):  # triangles (an OBJ face has at least three corners)
        f = corners.reshape(-1, 3)
    else:  # polygons: fans around each face's first corner
        rows = [_AFTER_SLASH.sub(b"", line).split() for line in lines]
        f = np.array([[r[0], r[i], r[i + 1]] for r in rows for i in range(1, len(r) - 1)],
                     dtype=np.int64).reshape(-1, 3)
    f = np.where(f < 0, f + len(v), f - 1)  # OBJ indices count from 1, negative ones from the end
    if len(f) and (f.min() < 0 or f.max() >= len(v)):
        raise ValueError(f"{file}: a face refers to a vertex it does not have")
    return v, f.astype(np.uint32)
