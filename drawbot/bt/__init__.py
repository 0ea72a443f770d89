"""Behaviour trees as data: the skill registry, the YAML loader and status snapshots."""
