"""Which rack pen draws which layer of the artwork: by colour, by name, or as listed.

Three ways, as a tree's ``pens:`` asks:

* none given: each layer's pen is the rack pen nearest the layer's colour
  (:func:`nearest_pen`: by hue for a coloured layer, so an orange layer goes to the red pen;
  by lightness for a grey one, so dark grey goes to the black);
* a list: layer i is drawn by the i-th pen; fewer pens than layers is an error naming both
  lists (the pens never wrap round silently);
* a mapping of layer names or colours to pens (``{outline: red, "#000000": black}``); a
  layer it does not name falls back to the nearest colour, and a key naming no layer is
  an error.

Several layers may share a pen: it draws them in turn.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

RGB = tuple[float, float, float]


@dataclass(frozen=True)
class PenChoice:
    """One layer's pen and why: ``how`` is "listed", "named", "by colour" or
    "nearest colour"."""

    layer: str
    colour: str
    pen: str
    how: str

    def describe(self) -> str:
        return f"layer '{self.layer}' ({self.colour}) -> {self.pen} ({self.how})"


def parse_colour(text: str) -> RGB | None:
    """``"#rrggbb"``, ``"#rgb"`` or a CSS colour name as sRGB in [0, 1]; None when unreadable."""
    value = text.strip().lower()
    if value.startswith("#") and len(value) in (4, 7):
        digits = value[1:]
        if len(digits) == 3:
            digits = "".join(c * 2 for c in digits)
        try:
            return tuple(int(digits[i:i + 2], 16) / 255.0 for i in (0, 2, 4))  # type: ignore[return-value]
        except ValueError:
            return None
    import svgelements

    try:
        colour = svgelements.Color(value)
    except (ValueError, TypeError):
        return None
    if colour.value is None or (value not in ("black", "#000", "#000000") and colour.value == 0xFF):
        return None  # svgelements reads an unknown name as opaque black
    return (colour.red / 255.0, colour.green / 255.0, colour.blue / 255.0)


def _lab(rgb: RGB) -> np.ndarray:
    """sRGB in [0, 1] to CIE L*a*b* (D65)."""
    c = np.asarray(rgb, dtype=float)
    linear = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    m = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]])
    xyz = m @ linear / np.array([0.95047, 1.0, 1.08883])
    f = np.where(xyz > (6 / 29) ** 3, np.cbrt(xyz), xyz / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.array([116 * f[1] - 16, 500 * (f[0] - f[1]), 200 * (f[1] - f[2])])


#: Chroma (C*ab) below which a colour counts as grey: it goes to the pen nearest in lightness.
GREY_CHROMA = 15.0


def nearest_pen(colour: str, rack: Mapping[str, RGB]) -> str:
    """The rack pen nearest ``colour`` (the first pen for an unreadable one).

    A coloured layer goes to the coloured pen of the nearest hue (in CIE L*a*b*), so tab:blue
    #1f77b4 is the blue pen's although the black pen is nearer in plain L*a*b* distance; a
    grey layer, or any layer when the rack has no coloured pen, to the pen nearest in
    L*a*b*."""
    rgb = parse_colour(colour)
    names = list(rack)
    if rgb is None:
        return names[0]
    target = _lab(rgb)
    labs = {n: _lab(rack[n][:3]) for n in names}
    coloured = [n for n in names if np.hypot(*labs[n][1:]) >= GREY_CHROMA]
    if np.hypot(*target[1:]) >= GREY_CHROMA and coloured:
        hue = np.arctan2(target[2], target[1])
        gaps = [abs(np.angle(np.exp(1j * (np.arctan2(labs[n][2], labs[n][1]) - hue)))) for n in coloured]
        return coloured[int(np.argmin(gaps))]
    distances = [float(np.linalg.norm(labs[n] - target)) for n in names]
    return names[int(np.argmin(distances))]


def assign_pens(layers: Sequence[tuple[str, str]], rack: Mapping[str, RGB],
                pens: Sequence[str] | Mapping[str, str] | None) -> tuple[list[PenChoice], list[str]]:
    """Each layer's pen, and warnings (pens listed but never used).

    ``layers``: (name, colour) per layer in drawing order; ``rack``: pen name -> RGB(A) in
    [0, 1]; ``pens``: the tree's ``pens:`` (None, a list or a mapping). Raises ValueError
    for fewer pens than layers or a mapping key naming no layer or colour.
    """
    if not rack:
        raise ValueError("the rack holds no pen")
    names = [name for name, _ in layers]
    if pens is None:
        return [PenChoice(n, c, nearest_pen(c, rack), "nearest colour") for n, c in layers], []
    if isinstance(pens, Mapping):
        return _by_mapping(layers, rack, pens), []
    listed = list(pens)
    if len(listed) < len(layers):
        raise ValueError(f"the artwork has {len(layers)} layers ({', '.join(names)}) but {len(listed)} "
                         f"pen(s) are listed ({', '.join(listed) or 'none'}): list a pen per layer, map "
                         "layers to pens by name or colour (pens: {layer: pen}), or leave pens out to "
                         "choose by colour")
    warnings = []
    if len(listed) > len(layers):
        warnings.append(f"pens {', '.join(listed[len(layers):])} are listed but the artwork has only "
                        f"{len(layers)} layer(s) ({', '.join(names)}); they draw nothing")
    return [PenChoice(n, c, listed[i], "listed") for i, (n, c) in enumerate(layers)], warnings


def _by_mapping(layers: Sequence[tuple[str, str]], rack: Mapping[str, RGB],
                pens: Mapping[str, str]) -> list[PenChoice]:
    by_colour = {}
    for key in pens:
        rgb = parse_colour(key) if key not in {n for n, _ in layers} else None
        if rgb is not None:
            by_colour[hex_colour(rgb)] = pens[key]
    used: set[str] = set()
    out = []
    for name, colour in layers:
        rgb = parse_colour(colour)
        hexed = hex_colour(rgb) if rgb is not None else None
        if name in pens:
            out.append(PenChoice(name, colour, pens[name], "named"))
            used.add(name)
        elif hexed is not None and hexed in by_colour:
            out.append(PenChoice(name, colour, by_colour[hexed], "by colour"))
            used.update(k for k in pens if parse_colour(k) is not None and hex_colour(parse_colour(k)) == hexed)
        else:
            out.append(PenChoice(name, colour, nearest_pen(colour, rack), "nearest colour"))
    unknown = [k for k in pens if k not in used]
    if unknown:
        listing = ", ".join(f"'{n}' ({c})" for n, c in layers)
        raise ValueError(f"{', '.join(repr(k) for k in unknown)} names no layer or colour of the "
                         f"artwork; its layers: {listing}")
    return out


def hex_colour(rgb: Sequence[float] | None) -> str:
    """sRGB in [0, 1] (the first three values) as ``"#rrggbb"``."""
    assert rgb is not None
    return "#" + "".join(f"{round(255 * min(max(float(v), 0.0), 1.0)):02x}" for v in list(rgb)[:3])
