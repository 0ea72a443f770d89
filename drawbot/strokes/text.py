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


def load_font(font: str) -> HersheyFonts:
    """A Hershey font by name (``futural``, ...) or from a Hershey ``.jhf`` file.
    Raises DrawbotError for an unknown name or an unreadable file."""
    fonts = HersheyFonts()
    if font in fonts.default_font_names:
        fonts.load_default_font(font)
        return fonts
    if font.endswith(".jhf") or "/" in font:
        try:
            fonts.load_font_file(font)
        except (OSError, ValueError, IndexError) as exc:
            raise DrawbotError(f"cannot read Hershey font file {font!r}: {exc}") from exc
        if not fonts.all_glyphs:
            raise DrawbotError(f"Hershey font file {font!r} holds no glyph")
        return fonts
    raise DrawbotError(f"unknown Hershey font {font!r}; known: {', '.join(fonts.default_font_names)}, "
                       "or a .jhf font file")


def missing_glyphs(text: str, font: str = "futural") -> list[str]:
    """The characters of ``text`` that ``font`` has no glyph for, each once, in order."""
    glyphs = load_font(font).all_glyphs
    return list(dict.fromkeys(ch for ch in text if ch not in glyphs))


def describe_chars(chars: list[str]) -> str:
    """``['Ä', '😀']`` -> ``"'Ä' (U+00C4), '😀' (U+1F600)"``."""
    return ", ".join(f"{ch!r} (U+{ord(ch):04X})" for ch in chars)


def text_drawing(text: str, cap_height_m: float = 0.020, font: str = "futural",
                 layer_per_letter: bool = False, color: str = "#000000",
                 letter_colors: tuple[str, ...] = DEFAULT_COLORS) -> Drawing:
    """Render ``text`` as single-line strokes, base line on y = 0, starting at x = 0.

    cap_height_m: height of capital letters [m]. With ``layer_per_letter`` each
    visible character is its own layer (named ``"<index>:<char>"``) coloured
    from ``letter_colors`` in turn; otherwise one layer named ``"text"``.
    ``font`` is a Hershey font name or a ``.jhf`` file (:func:`load_font`). A character the
    font lacks is skipped with a warning naming it (the tree loader refuses such a text).
    Raises DrawbotError for an unknown font or a text with no drawable glyph.
    """
    glyphs = load_font(font).all_glyphs
    scale = cap_height_m / (_BASE_LINE - _CAP_LINE)
    x_offset = 0.0
    letters: list[tuple[str, list[Stroke]]] = []
    for ch in text:
        glyph = glyphs.get(ch)
        if glyph is None:
            _log.warning("text: font %s has no glyph for %s; skipped", font, describe_chars([ch]))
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
