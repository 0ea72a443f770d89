"""Joint-space trajectories: how the arm moves in time.

:mod:`~drawbot.trajectory.limits` (velocity, acceleration and jerk limits),
:mod:`~drawbot.trajectory.rrt` (RRT-Connect paths through OMPL),
:mod:`~drawbot.trajectory.timing` (time-parameterisation with ruckig and toppra, and
checks of a timed path), :mod:`~drawbot.trajectory.stroke_timing` (a drawing segment
under joint limits and a pen-tip speed limit) and :mod:`~drawbot.trajectory.moves`
(single joint and Cartesian moves planned against callables of the belief world).
What a task needs moved, and where, is :mod:`drawbot.planning`.
"""
