"""drawbot: map vector artwork onto 3D surfaces and draw it with a robot arm.

The core package is simulator-free: it never imports pybullet. The simulated
world lives in :mod:`sim`, the behaviour-tree skills in :mod:`skills`, and the
command-line entry points in :mod:`drawbot.cli` (which nothing imports).
"""

from drawbot.errors import (
    ConfigError,
    DrawbotError,
    ExecutionError,
    MappingError,
    PerceptionError,
    PlanningFailed,
)

__version__ = "0.1.0"

__all__ = [
    "ConfigError",
    "DrawbotError",
    "ExecutionError",
    "MappingError",
    "PerceptionError",
    "PlanningFailed",
    "__version__",
]
