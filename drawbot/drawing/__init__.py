"""Drawing jobs: mapped strokes turned into per-pen plans, and their ground-truth metrics."""

from drawbot.drawing.plan import LayerPlan, StrokePlan, layer_plans

__all__ = ["LayerPlan", "StrokePlan", "layer_plans"]
