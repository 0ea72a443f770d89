"""Typed configuration of a run: scene, plant, camera and faults (pure dataclasses, SI units)."""
