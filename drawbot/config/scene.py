"""Scene configuration: the world a tree runs in.

Frames: the world frame has its origin at the robot base, z up, on the table
top (z = 0 is the table surface). All lengths in m, angles in rad, masses in kg.
Every class is a frozen dataclass built from the tree file's ``scene:`` and
``faults:`` sections; string quantities such as "25mm" are parsed at load time.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from drawbot.bt.registry import ParamError, file_path, quantity
from drawbot.errors import ConfigError

RGBA = tuple[float, float, float, float]

PEN_COLOURS: dict[str, RGBA] = {
    "red": (0.85, 0.10, 0.10, 1.0),
    "green": (0.10, 0.65, 0.15, 1.0),
    "blue": (0.10, 0.25, 0.85, 1.0),
    "black": (0.05, 0.05, 0.05, 1.0),
}


@dataclass(frozen=True)
class PenSpec:
    """A pen generated from parameters: conical tip down, barrel, cap step and clip on top.

    The pen frame has its origin at the tip apex, +z along the axis toward the
    cap, +x toward the clip. The cap step breaks the symmetry along the axis,
    the clip the symmetry about it.
    """

    name: str
    colour: tuple[float, float, float, float] = (0.05, 0.05, 0.05, 1.0)
    length: float = quantity("length", 0.140)
    barrel_radius: float = quantity("length", 0.006)
    tip_length: float = quantity("length", 0.016)
    tip_base_radius: float = quantity("length", 0.0042)
    tip_apex_radius: float = quantity("length", 0.0006)
    cap_length: float = quantity("length", 0.045)
    cap_radius: float = quantity("length", 0.0068)
    clip_length: float = quantity("length", 0.035)
    clip_width: float = quantity("length", 0.004)
    clip_thickness: float = quantity("length", 0.0015)
    clip_gap: float = quantity("length", 0.0008)
    mass: float = quantity("mass", 0.015)
    lateral_friction: float = 0.9

    def validate(self, context: object = None) -> None:
        """ParamError on a colour outside 0..1 or a negative friction."""
        check_surface(self.colour, self.lateral_friction)


def default_pens() -> tuple[PenSpec, ...]:
    """The four pens of the paper's multi-colour tasks: red, green, blue, black."""
    return tuple(PenSpec(name=n, colour=c) for n, c in PEN_COLOURS.items())


#: Margin [m] of the rack's base plate around its sleeves.
RACK_PLATE_MARGIN = 0.012


@dataclass(frozen=True)
class RackSpec:
    """A rack of square sleeves along +x (in the rack frame), one pen per slot, tip down.

    The default yaw lays the row of slots across the ray from the robot base,
    so every pen is approached from the robot's side with the fingers opening
    along the row.
    """

    position: tuple[float, float] = quantity("length", (0.42, 0.30))
    yaw: float = quantity("angle", 2.1934)
    slot_spacing: float = quantity("length", 0.060)
    slot_inner: float = quantity("length", 0.0150)
    wall: float = quantity("length", 0.004)
    depth: float = quantity("length", 0.050)
    base_thickness: float = quantity("length", 0.008)

    def validate(self, context: object = None) -> None:
        """ParamError on ``slot_spacing`` when neighbouring sleeves overlap."""
        outer = self.slot_inner + 2 * self.wall
        if self.slot_spacing < outer:
            raise ParamError("slot_spacing", f"the sleeves overlap: {self.slot_spacing * 1e3:g} mm is under a sleeve's "
                                             f"outside width ({outer * 1e3:g} mm: slot_inner + 2 wall)")

    def plate_half_extents(self, n_slots: int) -> tuple[float, float]:
        """Half extents (x, y) [m] of the base plate of a rack of ``n_slots`` sleeves, in the
        rack frame: the row of sleeves and :data:`RACK_PLATE_MARGIN` around it."""
        outer = self.slot_inner + 2 * self.wall
        return (0.5 * (n_slots - 1) * self.slot_spacing + 0.5 * outer + RACK_PLATE_MARGIN,
                0.5 * outer + RACK_PLATE_MARGIN)


#: A target's sides [m] lie in this range: the arm's workspace and the pens' reach.
MIN_TARGET_M = 0.005
MAX_TARGET_M = 1.0
#: A mesh file's object is at least this large [m] across (after ``units`` and ``scale``): smaller
#: is a file read in the wrong unit far more often than a real object.
MIN_MESH_M = 0.01
#: No pen tip reaches further [m] from the robot base's vertical axis: the Panda's reach (855 mm,
#: Franka Emika's datasheet) and a pen's length past the fingers, rounded up.
REACH_WITH_PEN_M = 1.0
#: The units a mesh file may be written in (``TargetSpec.units``), in metres.
MESH_UNITS_M: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}


@dataclass(frozen=True)
class TargetSpec:
    """The object to draw on, standing on the table.

    ``shape`` selects the geometry: a cylinder (``radius``, ``height``), a box
    (``size``), a sphere (``radius``), a helmet-like shell (``size``: width, length,
    height), the Stanford bunny from pybullet_data or
    a mesh file (``mesh``), scaled by ``scale``. ``position`` is the (x, y) of
    its footprint centre; it rests on the table.

    A mesh file (OBJ, STL, PLY, OFF, GLB/glTF; a file of several meshes is joined) is read
    in ``units``, then multiplied by ``scale``, turned by ``rpy`` (roll, pitch, yaw about the
    file's fixed x, y, z axes: ``[90deg, 0, 0]`` stands a y-up file upright) and rested on
    the table on its lowest point; ``yaw`` then turns it about the vertical. Loading
    repairs it (:func:`drawbot.surfaces.targets.load_mesh_file`): seams welded, degenerate
    and duplicate faces dropped, normals made consistent and outward. Open surfaces (a
    scan, a shell) are accepted.
    """

    shape: Literal["cylinder", "box", "sphere", "bunny", "mesh", "helmet"] = "cylinder"
    radius: float = quantity("length", 0.040, low=MIN_TARGET_M / 2, high=MAX_TARGET_M / 2,
                             what="a target's radius")
    height: float = quantity("length", 0.100, low=MIN_TARGET_M, high=MAX_TARGET_M,
                             what="a target's height")
    size: tuple[float, float, float] = quantity("length", (0.10, 0.10, 0.10), low=MIN_TARGET_M,
                                                high=MAX_TARGET_M, what="a target's side")
    mesh: str = file_path(kind="mesh")
    units: Literal["m", "cm", "mm", "in"] = "m"  # the mesh file's length unit
    scale: float = 1.0
    rpy: tuple[float, float, float] = quantity("angle", (0.0, 0.0, 0.0))  # the mesh file's turn
    position: tuple[float, float] = quantity("length", (0.55, -0.12))
    yaw: float = quantity("angle", 0.0)
    colour: tuple[float, float, float, float] = (0.92, 0.90, 0.85, 1.0)
    lateral_friction: float = 0.5
    lying: bool = False  # a cylinder on its side, its axis along the object's x (turned by ``yaw``)

    def validate(self, context: object = None) -> None:
        """A target the robot can hold a pen to: a positive scale, a mesh file for ``shape:
        mesh`` that loads and can be repaired, and every side between :data:`MIN_TARGET_M` and
        :data:`MAX_TARGET_M`; a mesh file's object is also at least :data:`MIN_MESH_M` across
        (measured after ``units``, ``scale`` and ``rpy``); a colour in 0..1 and a friction of
        at least 0. Raises ParamError."""
        check_surface(self.colour, self.lateral_friction)
        if not self.scale > 0:
            raise ParamError("scale", f"scale must be positive, got {self.scale}")
        if self.shape != "mesh":
            for key, given in (("units", self.units != "m"), ("rpy", any(self.rpy))):
                if given:
                    raise ParamError(key, f"'{key}' applies to a mesh file (shape: mesh), not to a {self.shape}")
            if self.shape != "bunny":
                self._check_reach(self._footprint_radius())
            return
        if not self.mesh:
            raise ParamError("mesh", "a target of shape 'mesh' needs a mesh file ('mesh: FILE')")
        from drawbot.surfaces.targets import target_facts

        try:
            extents = np.asarray(target_facts(self).extents_m)
        except ConfigError as exc:
            raise ParamError("mesh", exc.reason.removeprefix("target.mesh: ")) from exc
        big, small = float(extents.max()), float(extents.min())
        if MIN_MESH_M <= big <= MAX_TARGET_M and small >= MIN_TARGET_M:
            self._check_reach(0.5 * float(np.hypot(extents[0], extents[1])))
            return
        if big > MAX_TARGET_M:
            limit = f"over the limit of {MAX_TARGET_M:g} m"
        elif big < MIN_MESH_M:
            limit = f"under the limit of {MIN_MESH_M * 1e3:.0f} mm"
        else:
            limit = f"thinner than {MIN_TARGET_M * 1e3:.0f} mm"
        key = "units" if self.units != "m" else "scale" if self.scale != 1.0 else "mesh"
        unit = {"m": "metres", "cm": "centimetres", "mm": "millimetres", "in": "inches"}[self.units]
        raise ParamError(key, f"the mesh, read in {unit} at scale {self.scale:g}, is {_sides(extents)}: {limit} "
                         f"(a mesh target is {MIN_MESH_M * 1e3:.0f} mm to {MAX_TARGET_M:g} m across, no side under "
                         f"{MIN_TARGET_M * 1e3:.0f} mm); give the file's unit with 'units:' (m, cm, mm or in)")


    def _footprint_radius(self) -> float:
        """The radius [m] of a circle about ``position`` that holds a primitive's footprint."""
        if self.shape in ("cylinder", "sphere"):
            return self.height / 2 if self.shape == "cylinder" and self.lying else self.radius
        return 0.5 * float(np.hypot(self.size[0], self.size[1]))

    def _check_reach(self, footprint_radius_m: float) -> None:
        """ParamError on ``position`` when no part of the footprint (within ``footprint_radius_m``
        of the position) is within :data:`REACH_WITH_PEN_M` of the robot base."""
        near = float(np.hypot(*self.position)) - footprint_radius_m
        if near > REACH_WITH_PEN_M:
            raise ParamError("position", f"the target's nearest side is {near:.2f} m from the robot base, beyond "
                             f"what the arm reaches with a pen ({REACH_WITH_PEN_M:g} m): put it within about "
                             "0.4-0.7 m of the base (the world's origin)")


def check_surface(colour: tuple[float, ...], friction: float) -> None:
    """ParamError on ``colour`` (RGBA) outside 0..1 or a negative ``lateral_friction``."""
    if len(colour) != 4 or not all(0.0 <= c <= 1.0 for c in colour):
        raise ParamError("colour", f"a colour is 4 values (RGBA) from 0 to 1, got {list(colour)}")
    if friction < 0.0:
        raise ParamError("lateral_friction", f"a friction coefficient is at least 0, got {friction:g}")


def _sides(extents_m: np.ndarray) -> str:
    """Extents as "100 x 100 x 100 m" (from 1 m) or "40 x 80 x 0.1 mm"."""
    if float(extents_m.max()) >= 1.0:
        return " x ".join(f"{e:.3g}" for e in extents_m) + " m"
    return " x ".join(f"{e * 1e3:.3g}" for e in extents_m) + " mm"


@dataclass(frozen=True)
class CameraSpec:
    """A depth camera looking down at the workspace (defaults near a PhoXi 3D Scanner M).

    Intrinsics in pixels; ``fx``/``fy`` of 0 derive them from ``fov_y``.
    Depth noise is Gaussian along each ray with ``depth_noise_sigma`` [m].
    """

    width: int = 1032
    height: int = 772
    fov_y: float = quantity("angle", 0.7854)
    fx: float = 0.0
    fy: float = 0.0
    cx: float = 0.0
    cy: float = 0.0
    position: tuple[float, float, float] = quantity("length", (0.50, 0.05, 1.00))
    look_at: tuple[float, float, float] = quantity("length", (0.50, 0.05, 0.0))
    up: tuple[float, float, float] = (1.0, 0.0, 0.0)
    near: float = quantity("length", 0.3)
    far: float = quantity("length", 2.0)
    depth_noise_sigma: float = quantity("length", 0.0005)
    renderer: Literal["auto", "egl", "tiny"] = "auto"


@dataclass(frozen=True)
class PlantSpec:
    """Physics settings of the plant world.

    240 Hz with 50 solver iterations: trees/pick_place.yaml ran in 25 s wall
    with 50 iterations against 47 s with 150, with the same pen placement
    (all pens within 1 mm and 2.6 deg of their slots over two seeds). The grip
    is a fixed constraint, so friction fidelity does not need more.
    """

    rate_hz: float = quantity("frequency", 240.0)
    solver_iterations: int = 50
    gripper_force: float = quantity("force", 20.0)
    ft_noise_sigma: float = quantity("force", 0.05)
    ink_threshold: float = quantity("force", 0.5)  # tip normal force that leaves ink
    encoder_noise_sigma: float = quantity("angle", 0.0)
    #: hold pens at rest in place while the robot is away (sim/plant.py, "parking")
    park_resting_pens: bool = True
    #: switch off the collisions of arm links far from a mesh target (sim/culling.py)
    cull_far_links: bool = True


@dataclass(frozen=True)
class SceneConfig:
    """The ``scene:`` section of a tree file."""

    pens: tuple[PenSpec, ...] = field(default_factory=default_pens)
    rack: RackSpec = field(default_factory=RackSpec)
    target: TargetSpec = field(default_factory=TargetSpec)
    camera: CameraSpec = field(default_factory=CameraSpec)
    plant: PlantSpec = field(default_factory=PlantSpec)

    def validate(self, context: object = None) -> None:
        """ParamError on ``target``, ``rack`` or ``camera`` when the scene cannot be set up as
        given: :func:`drawbot.config.scene_checks.check_scene`."""
        from drawbot.config.scene_checks import check_scene

        check_scene(self)

    def target_problem(self, position: tuple[float, float]) -> str:
        """Why the target cannot stand at ``position`` (x, y) [m], "" when it can
        (:func:`drawbot.config.scene_checks.target_problem`)."""
        from drawbot.config.scene_checks import target_problem

        return target_problem(self, position)


@dataclass(frozen=True)
class GraspFault:
    """Seeded in-hand displacement applied when the gripper closes on a pen.

    The axial shift is uniform in [-axial, axial] along the pen axis; the tilt
    is uniform in [0, tilt] about a random axis perpendicular to the pen axis.
    """

    axial: float = quantity("length", 0.002, low=0.0, what="a grasp fault's axial range")
    tilt: float = quantity("angle", 0.035, low=0.0, what="a grasp fault's tilt range")

    def validate(self, context: object = None) -> None:
        """ParamError on ``axial`` when a slide that large would take a grip off the pen: from
        some grasp height of some pen of the loader's scene past its top, or down onto its tip
        cone (the grasp heights are the annotated ones, :func:`drawbot.grasping.annotate.candidate_heights`)."""
        from drawbot.grasping.annotate import AnnotationPlan, candidate_heights

        scene = getattr(context, "scene", None)
        if not isinstance(scene, SceneConfig) or self.axial == 0.0:
            return
        for pen in scene.pens:
            heights = [h for h, _ in candidate_heights(pen, AnnotationPlan())]
            margin = min(min(h - pen.tip_length, pen.length - h) for h in heights)
            if self.axial > margin:
                raise ParamError("axial", f"a slide of up to {self.axial * 1e3:g} mm would take the grip off pen "
                                          f"{pen.name!r}: it is held from {min(heights) * 1e3:.1f} to "
                                          f"{max(heights) * 1e3:.1f} mm up its {pen.length * 1e3:g} mm, "
                                          f"{margin * 1e3:.1f} mm from its tip cone or top at the nearest")


@dataclass(frozen=True)
class TargetFault:
    """The true target displaced from where the scene (and so perception) put it.

    ``offset`` [m] and ``yaw`` [rad] move the plant's target when ``when`` happens:
    at the start (perception sees the displaced object) or at the first grasp
    (after perception looked: the belief is then wrong by the offset).
    """

    offset: tuple[float, float, float] = quantity("length", (0.0, 0.0, 0.0))
    yaw: float = quantity("angle", 0.0)
    when: Literal["start", "first_grasp"] = "first_grasp"

    def validate(self, context: object = None) -> None:
        """ParamError on ``offset`` when it lifts or sinks the target (the object rests on the
        table) or moves it where it cannot stand (:meth:`SceneConfig.target_problem`: off the
        table, on the robot's base or on the rack), checked against the loader's scene."""
        if self.offset[2] != 0.0:
            raise ParamError("offset", f"a target fault moves the object on the table: its z must be 0, got "
                                       f"{self.offset[2] * 1e3:g} mm")
        scene = getattr(context, "scene", None)
        if isinstance(scene, SceneConfig):
            x, y = scene.target.position
            problem = scene.target_problem((x + self.offset[0], y + self.offset[1]))
            if problem:
                raise ParamError("offset", f"the fault moves the target where it cannot stand: {problem}")


@dataclass(frozen=True)
class CameraFault:
    """Calibration error: the camera's true pose differs from the calibrated one it reports
    clouds with, by ``offset`` [m] and ``rotation`` (roll, pitch, yaw) [rad] in the camera frame."""

    offset: tuple[float, float, float] = quantity("length", (0.0, 0.0, 0.0))
    rotation: tuple[float, float, float] = quantity("angle", (0.0, 0.0, 0.0))


@dataclass(frozen=True)
class ContactFault:
    """Contact properties that produce the paper's drawing errors.

    ``tip_friction`` is the pen tip's friction on the target (sliding needs lateral
    force); ``hold_force`` [N] caps the in-hand grip per axis: beyond it the pen
    slips in the hand and stays where it slipped to. ``target_stiffness`` [N/m] and
    ``target_damping`` make the target compliant (0: rigid).
    """

    tip_friction: float = 0.3
    hold_force: float = quantity("force", 50.0)
    target_stiffness: float = quantity("stiffness", 0.0)
    target_damping: float = 0.0

    def validate(self, context: object = None) -> None:
        """ParamError on a negative friction, stiffness or damping, or a grip that holds nothing."""
        for key in ("tip_friction", "target_stiffness", "target_damping"):
            if getattr(self, key) < 0.0:
                raise ParamError(key, f"{key} must be at least 0, got {getattr(self, key):g}")
        if not self.hold_force > 0.0:
            raise ParamError("hold_force", f"the grip must hold with a positive force, got {self.hold_force:g} N")


@dataclass(frozen=True)
class FaultsConfig:
    """The ``faults:`` section of a tree file: seeded, physical sources of error."""

    grasp: GraspFault = field(default_factory=GraspFault)
    target: TargetFault = field(default_factory=TargetFault)
    camera: CameraFault = field(default_factory=CameraFault)
    contact: ContactFault = field(default_factory=ContactFault)
