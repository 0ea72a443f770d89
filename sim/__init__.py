"""The simulated world: the only package that imports pybullet.

* :mod:`sim.plant` — the physical world (ground truth, faults, sensors);
* :mod:`sim.robot` — the robot interface skills use to act on the plant;
* :mod:`sim.belief` — the planning world built from estimates (IK, collisions);
* :mod:`sim.bodies`, :mod:`sim.camera`, :mod:`sim.render` — scene objects, the depth camera, images.
"""
