"""Run results in words, shared by the printed run summary and the HTML report."""

from __future__ import annotations

from typing import Any


def touch_text(touch: dict[str, Any] | None) -> str:
    """metrics.json's ``touch``, in words ('' when nothing was touched)."""
    if not touch or not touch.get("readings"):
        return ""
    def vec(v: list[float]) -> str:
        return "[" + ", ".join(f"{x:.2f}" for x in v) + "] mm"
    return (f"{vec(touch['offset_mm'])} from {touch['readings']} contacts "
            f"(moved after perception: {vec(touch['moved_after_perception_mm'])})")
