"""The skills: thin py_trees behaviours registered by name for YAML trees.

Importing this package registers every skill.
"""

from skills import conditions, detect, draw, grasping, inhand, mapstrokes, motion, pick, place  # noqa: F401
from skills import recover, refine, show  # noqa: F401  (registration side effects)
