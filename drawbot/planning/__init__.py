"""Planning a pen's task: pen-pose sequences, kinematics, lines, transfers, probes and rolls.

Everything here works on callables and value types (no simulator):
:mod:`~drawbot.planning.penposes` (pen poses along mapped strokes, SLERP, pen-up
transitions), :mod:`~drawbot.planning.kinematics` (batched FK / IK of a serial
chain), :mod:`~drawbot.planning.task_motion` (the whole task motion for a common
grasp), :mod:`~drawbot.planning.refine` (refine and re-plan after in-hand
estimation), :mod:`~drawbot.planning.probes` and :mod:`~drawbot.planning.rolls`
(where to touch the target first, and the pen's roll about its axis per stroke). How
the arm moves in time is :mod:`drawbot.trajectory`.
"""
