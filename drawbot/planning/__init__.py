"""Planning the drawing motion: pen-pose sequences, kinematics, lines, transfers, drawing timing.

Everything here works on callables and value types (no simulator):
:mod:`~drawbot.planning.penposes` (pen poses along mapped strokes, SLERP, pen-up
transitions), :mod:`~drawbot.planning.kinematics` (batched FK / IK of a serial
chain), :mod:`~drawbot.planning.motion` (the whole task motion for a common
grasp), :mod:`~drawbot.planning.refine` (refine and re-plan after in-hand
estimation).
"""
