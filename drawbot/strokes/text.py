"""Single-stroke text from the Hershey fonts (``Hershey-Fonts`` package)."""

from __future__ import annotations

import logging

import numpy as np
from HersheyFonts import HersheyFonts

from drawbot.errors import DrawbotError
from drawbot.strokes.model import Drawing, Layer, Stroke

_log = logging.getLogger(__name__)

# Hershey glyphs put the cap line at y = -12 and the base line at y = 9 (y down).
_CAP_LINE = -12.0
_BASE_LINE = 9.0

DEFAULT_COLORS = ("#d62728", "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b")


def available_fonts() -> list[str]:
    return list(HersheyFonts().default_font_names)


def text_drawing(text: str, cap_height_m: float = 0.020, font: str = "futural",
                 layer_per_letter: bool = False, color: str = "#000000",
                 letter_colors: tuple[str, ...] = DEFAULT_COLORS) -> Drawing:
    """Render ``text`` as single-line strokes, base line on y = 0, starting at x = 0.

    cap_height_m: height of capital letters [m]. With ``layer_per_letter`` each
    visible character is its own layer (named ``"<index>:<char>"``) coloured
    from ``letter_colors`` in turn; otherwise one layer named ``"text"``.
    Raises DrawbotError for an unknown font or a text with no drawable glyph.
    """
    fonts = HersheyFonts()
    if font not in fonts.default_font_names:
        raise DrawbotError(f"unknown Hershey font {font!r}; known: "
                           f"{', '.join(fonts.default_font_names)}")
    fonts.load_default_font(font)
    glyphs = fonts.all_glyphs
    scale = cap_height_m / (_BASE_LINE - _CAP_LINE)
    x_offset = 0.0
    letters: list[tuple[str, list[Stroke]]] = []
    for ch in text:
        glyph = glyphs.get(ch)
        if glyph is None:
            _log.warning("text: no glyph for %r in font %s; skipped", ch, font)
            continue
        strokes = []
        for line in glyph.strokes:
            pts = np.array(line, dtype=float)
            if len(pts) == 0:
                continue
            xy = np.column_stack([(pts[:, 0] - glyph.left_offset) * scale + x_offset,
                                  (_BASE_LINE - pts[:, 1]) * scale])
            strokes.append(Stroke(xy))
        if strokes:
            letters.append((ch, strokes))
        x_offset += glyph.char_width * scale
    if not letters:
        raise DrawbotError(f"text {text!r} has no drawable glyph in font {font}")
    if layer_per_letter:
        return Drawing(tuple(
            Layer(f"{i}:{ch}", letter_colors[i % len(letter_colors)], tuple(strokes))
            for i, (ch, strokes) in enumerate(letters)))
    return Drawing((Layer("text", color, tuple(s for _, st in letters for s in st)),))
