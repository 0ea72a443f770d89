"""How the plant's contacts with a triangle-mesh target are made: Bullet's breaking threshold.

Bullet keeps the contacts of a pair of bodies in one persistent manifold of at most four
points. A pair's points are generated, and kept, while their distance is below its contact
breaking threshold: the smaller body's angular motion disc times a world-wide factor
(``gContactBreakingThreshold``, 0.02 by default), about 1.7 mm for the pen. Against a
primitive or a convex hull each convex part of the pen gives one point (one a step on the
primitive cylinder). Against a triangle mesh every triangle within the threshold gives one,
and at a facet edge the manifold held only points of the neighbouring triangles, 0.04 to
1.6 mm off, while the tip sank with no force until it was up to 1.2 mm inside the mesh;
the next contact came back as a spike. On a 128-section cylinder mesh at 20 mm/s (30 mm
circle, seed 0) that was 13 such drop-outs in 4.8 s of contact, each at a triangle edge,
and 80 % of the force in band against 99.8 % on the primitive cylinder.

With the factor at 0.002 (0.17 mm for the pen) only the triangles the tip touches give
points: no drop-outs, the tip rides on the mesh's 0.1 mm margin shell, and the cylinder
mesh has 99.9 % of the force in band. Scenes with primitive or convex targets keep
PyBullet's default, and their contacts.

The factor is one value in the process (a global of Bullet's, shared by every client, the
belief's too): each plant sets it when it is made, and puts the default back when it is
closed. The belief's collision checks count only penetrating contacts and explicit
closest-point clearances, which a narrower threshold does not lose.
"""

from __future__ import annotations

import pybullet as p

#: PyBullet's contact breaking threshold factor (Bullet's ``gContactBreakingThreshold``).
DEFAULT_BREAKING_FACTOR = 0.02
#: The factor with a triangle-mesh target: a pair's threshold is this times the smaller body's
#: angular motion disc, 0.17 mm for the default pen (measured: its contacts with the target are
#: reported up to 1.66 mm away at 0.02, 0.166 mm at 0.002; the cylinder mesh drew 99.9 % in band
#: from 0.0002 to 0.002, 99.6 % at 0.005).
TRIMESH_BREAKING_FACTOR = 0.002


def breaking_factor(triangle_mesh: bool) -> float:
    """The contact breaking threshold factor of a plant whose target is (or is not) a triangle mesh."""
    return TRIMESH_BREAKING_FACTOR if triangle_mesh else DEFAULT_BREAKING_FACTOR


def set_contact_breaking(client: int, triangle_mesh: bool) -> None:
    """Set the contact breaking threshold for a target that is (or is not) a triangle mesh.

    Before the first step: a manifold keeps the threshold it was made with."""
    p.setPhysicsEngineParameter(contactBreakingThreshold=breaking_factor(triangle_mesh), physicsClientId=client)
