"""The skills: thin py_trees behaviours registered by name for YAML trees.

Importing this package registers every skill.
"""

# Imported for their registration side effects.
from skills import (  # noqa: F401
    calibrate,
    conditions,
    detect,
    draw,
    grasping,
    inhand,
    map_check,
    mapstrokes,
    motion,
    pick,
    place,
    recover,
    refine,
    show,
)
