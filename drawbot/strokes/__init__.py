"""2D artwork: the drawing model, its sources (SVG, Hershey text, shapes) and operations."""

from drawbot.strokes.model import Drawing, Layer, Stroke

__all__ = ["Drawing", "Layer", "Stroke"]
