"""How the plant's contacts with a triangle-mesh target are made: Bullet's breaking threshold
and a stiff contact spring.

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

A triangle mesh's contact is also a stiff spring and damper, :data:`TRIMESH_CONTACT_STIFFNESS`
and :data:`TRIMESH_CONTACT_DAMPING` (0.03 mm of give at the 3 N drawing force), in place of
Bullet's rigid contact. Where the tip crosses an edge between two triangles, the triangle
beside the one under it adds a contact on their shared edge whose normal points from the edge
to the tip's rounded core (on a 2 deg roof of 3 mm triangles, the pen pressed 0.05 mm in:
12 deg off the faces 0.3 mm from the edge, 28 deg 0.6 mm from it). Bullet's internal-edge data
exist to turn such normals to the face's, but they are made only for triangles whose doubled
area exceeds 1e-4 m^2 (``btTriangleInfoMap::m_equalVertexThreshold``, 1e-8, against the squared
cross product; the same roof in 20 mm triangles had every normal within 1 deg, and a mesh scale
does not help: PyBullet applies it to the vertices first). Every triangle of a hand-held object
is smaller, so ``GEOM_CONCAVE_INTERNAL_EDGE`` changes nothing here, and a refined mesh would
only have more such edges. Drawing on the corpus's vase (rigid contact), 56 % of the tip's
contact points lay on edges, 18 deg (p50) and 42 deg (p95) off the smooth normal against 1 deg
on faces, and the true tip force was within 3 +- 1 N 78 % of the time (the soccerball: 59 %,
edge contacts 32 deg p50). Bullet solves a contact of stiffness k and damping d as a soft
constraint (erp = k dt / (k dt + d), cfm = 1 / (k dt + d): 0.81 and 0.0019 here at 240 Hz);
the normals stay as they are, but the force no longer jumps as the tip crosses edges. In band
(vase, soccerball, and the 96-section vase of tests/skills/test_skill_draw_facets.py drawn
where its surface faces 24 deg down):

==============  =====  ==========  =========
k [N/mm], d     vase   soccerball  test vase
==============  =====  ==========  =========
rigid           78 %   59 %        78.3 %
10, 20          -      89.5 %      -
20, 28          90 %   -           -
40, 60          92 %   94 %        -
100, 100        95 %   95 %        85.6 %
==============  =====  ==========  =========

Softer springs lost more elsewhere: a coarse icosphere (4.4 mm facets) drawn with the pen
along the normal was 98.7 % in band rigid, 85.6 % at 10 N/mm, 92.5 % at 20, 95.9 % at 40 and
97.8 % at 100. Ink is still recorded where the contact meets the target's surface.
"""

from __future__ import annotations

import math

import pybullet as p

#: PyBullet's contact breaking threshold factor (Bullet's ``gContactBreakingThreshold``).
DEFAULT_BREAKING_FACTOR = 0.02
#: The factor with a triangle-mesh target: a pair's threshold is this times the smaller body's
#: angular motion disc, 0.17 mm for the default pen (measured: its contacts with the target are
#: reported up to 1.66 mm away at 0.02, 0.166 mm at 0.002; the cylinder mesh drew 99.9 % in band
#: from 0.0002 to 0.002, 99.6 % at 0.005).
TRIMESH_BREAKING_FACTOR = 0.002
#: The contact spring of a triangle-mesh target [N/m] and its damper [N s/m] (see the module's
#: docstring). A target fault's ``target_stiffness`` replaces them.
TRIMESH_CONTACT_STIFFNESS = 1.0e5
TRIMESH_CONTACT_DAMPING = 100.0


def breaking_factor(triangle_mesh: bool) -> float:
    """The contact breaking threshold factor of a plant whose target is (or is not) a triangle mesh."""
    return TRIMESH_BREAKING_FACTOR if triangle_mesh else DEFAULT_BREAKING_FACTOR


def set_contact_breaking(client: int, triangle_mesh: bool) -> None:
    """Set the contact breaking threshold for a target that is (or is not) a triangle mesh.

    Before the first step: a manifold keeps the threshold it was made with."""
    p.setPhysicsEngineParameter(contactBreakingThreshold=breaking_factor(triangle_mesh), physicsClientId=client)


def contact_spring(triangle_mesh: bool, stiffness: float = 0.0, damping: float = 0.0) -> tuple[float, float] | None:
    """(stiffness [N/m], damping [N s/m]) of the target's contact, or None for a rigid one.

    ``stiffness`` and ``damping`` are a compliant-target fault's (0: none); without one, a
    triangle-mesh target gets :data:`TRIMESH_CONTACT_STIFFNESS` and its damper, and any other
    target stays rigid."""
    if stiffness > 0.0:
        return stiffness, damping or 2.0 * math.sqrt(stiffness) * 0.1
    if triangle_mesh:
        return TRIMESH_CONTACT_STIFFNESS, TRIMESH_CONTACT_DAMPING
    return None
