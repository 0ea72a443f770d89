"""The skills: thin py_trees behaviours registered by name for YAML trees.

Importing this package registers every skill.
"""

from skills import motion, pick, place, show  # noqa: F401  (registration side effects)
