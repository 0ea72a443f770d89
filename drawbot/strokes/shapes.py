"""Built-in test artwork: circle, star, the lattice of the paper's Table I, a pig face.

Every shape is centred on the page origin; sizes are in metres.
"""

from __future__ import annotations

import numpy as np

from drawbot.strokes.model import Drawing, Layer, Stroke


def circle(radius_m: float, n_points: int = 72, center_m: tuple[float, float] = (0.0, 0.0),
           closed: bool = True) -> Stroke:
    """A circle of ``n_points`` distinct points; ``closed`` repeats the first point at the end."""
    if radius_m <= 0 or n_points < 3:
        raise ValueError(f"circle: need radius > 0 and n_points >= 3, got {radius_m}, {n_points}")
    t = np.linspace(0.0, 2.0 * np.pi, n_points, endpoint=False)
    if closed:
        t = np.append(t, 2.0 * np.pi)
    return Stroke(np.column_stack([np.cos(t), np.sin(t)]) * radius_m + np.asarray(center_m))


def ellipse(rx_m: float, ry_m: float, n_points: int = 72,
            center_m: tuple[float, float] = (0.0, 0.0), start_rad: float = 0.0,
            stop_rad: float = 2.0 * np.pi, rotation_rad: float = 0.0) -> Stroke:
    """An elliptical arc from ``start_rad`` to ``stop_rad`` (both ends included)."""
    t = np.linspace(start_rad, stop_rad, n_points)
    local = np.column_stack([rx_m * np.cos(t), ry_m * np.sin(t)])
    c, s = np.cos(rotation_rad), np.sin(rotation_rad)
    return Stroke(local @ np.array([[c, s], [-s, c]]) + np.asarray(center_m))


def star(outer_radius_m: float, inner_radius_m: float | None = None, n_tips: int = 5,
         points_per_edge: int = 10) -> Stroke:
    """A closed star polygon, first tip pointing along +y, edges resampled evenly."""
    if n_tips < 2:
        raise ValueError(f"star: need n_tips >= 2, got {n_tips}")
    inner = 0.382 * outer_radius_m if inner_radius_m is None else inner_radius_m
    angles = np.pi / 2 + np.arange(2 * n_tips) * np.pi / n_tips
    radii = np.where(np.arange(2 * n_tips) % 2 == 0, outer_radius_m, inner)
    corners = np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
    corners = np.vstack([corners, corners[:1]])
    t = np.linspace(0.0, 1.0, points_per_edge, endpoint=False)[:, None]
    edges = [a + t * (b - a) for a, b in zip(corners[:-1], corners[1:], strict=True)]
    return Stroke(np.vstack(edges + [corners[-1:]]))


def lattice(size_m: float = 0.080, n_lines_per_axis: int = 9,
            points_per_stroke: int = 81) -> tuple[Stroke, ...]:
    """The lattice of the paper's Table I: a grid of boxes.

    ``n_lines_per_axis`` horizontal strokes (bottom to top) followed by as many
    vertical strokes (left to right), each with ``points_per_stroke`` evenly
    spaced points across the full ``size_m``. Table I: 80 mm, 9 + 9 strokes,
    81 points (1 mm spacing); for the sphere 60 mm, 7 + 7, 61 points.
    """
    half = size_m / 2.0
    offsets = np.linspace(-half, half, n_lines_per_axis)
    along = np.linspace(-half, half, points_per_stroke)
    horizontal = [Stroke(np.column_stack([along, np.full_like(along, y)])) for y in offsets]
    vertical = [Stroke(np.column_stack([np.full_like(along, x), along])) for x in offsets]
    return tuple(horizontal + vertical)


def lattice_drawing(size_m: float = 0.080, n_lines_per_axis: int = 9,
                    points_per_stroke: int = 81) -> Drawing:
    return Drawing.single(lattice(size_m, n_lines_per_axis, points_per_stroke), name="lattice")


def pig_face(width_m: float = 0.040) -> Drawing:
    """A Peppa-like pig face from small primitives, three pens.

    Layers: ``outline`` (pink: head, snout, ears, smile), ``eyes`` (black: eyes,
    pupils, nostrils) and ``cheek`` (red). The face is ``width_m`` wide.
    """
    u = width_m / 100.0  # the face is designed on a 100-unit canvas
    head = ellipse(38 * u, 30 * u, 90, (0.0, -5 * u))
    snout = ellipse(16 * u, 12 * u, 48, (40 * u, 8 * u), rotation_rad=0.3)
    ear_l = ellipse(6 * u, 12 * u, 30, (-12 * u, 32 * u), rotation_rad=0.2)
    ear_r = ellipse(6 * u, 12 * u, 30, (6 * u, 33 * u), rotation_rad=-0.1)
    smile = ellipse(18 * u, 10 * u, 30, (8 * u, -18 * u), start_rad=np.pi * 1.15,
                    stop_rad=np.pi * 1.85)
    eye_l = circle(6 * u, 30, (10 * u, 12 * u))
    eye_r = circle(6 * u, 30, (24 * u, 15 * u))
    pupil_l = circle(2 * u, 16, (12 * u, 12 * u))
    pupil_r = circle(2 * u, 16, (26 * u, 15 * u))
    nostril_l = circle(2.5 * u, 16, (36 * u, 9 * u))
    nostril_r = circle(2.5 * u, 16, (45 * u, 11 * u))
    cheek = circle(7 * u, 36, (-16 * u, -10 * u))
    return Drawing((
        Layer("outline", "#ff8fb1", (head, snout, ear_l, ear_r, smile)),
        Layer("eyes", "#000000", (eye_l, eye_r, pupil_l, pupil_r, nostril_l, nostril_r)),
        Layer("cheek", "#e0204a", (cheek,)),
    ))
