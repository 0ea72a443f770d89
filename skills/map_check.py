"""A tree check: every MapStrokes of a tree maps its artwork on the modelled target at the
scene's pose, so an artwork that cannot be mapped (off the surface, onto the face the target
stands on, no surface at the anchor height) is refused at load and by ``--check``, not when
the robot reaches it."""

from __future__ import annotations

from typing import Any

from drawbot.bt.loader import register_tree_check
from drawbot.errors import ConfigError, DrawbotError, MappingError
from drawbot.geometry import Pose
from skills.mapstrokes import MapStrokesParams, map_artwork


def nominal_target(target: Any) -> tuple[Any, Pose]:
    """The modelled target's mesh (object frame [m]) and T_world_object where the scene stands it
    (as the plant spawns it: at ``position`` on the table, turned by ``yaw``)."""
    from scipy.spatial.transform import Rotation

    from drawbot.surfaces.targets import target_mesh
    from sim.bodies import BUNNY_FILE

    T = Pose((target.position[0], target.position[1], 0.0), Rotation.from_euler("z", target.yaw).as_quat())
    return target_mesh(target, BUNNY_FILE), T


@register_tree_check
def check_mapping(tree_file: Any) -> None:
    """MapStrokes' artwork maps on the modelled target at its nominal pose. A tree that scans the
    target (DetectScene with ``target_model: cloud``) maps on the scan, which only the camera
    gives: it is not checked here."""
    from skills.detect import DetectSceneParams

    specs = [s for s in tree_file.root.walk() if s.kind == "skill"]
    if any(isinstance(s.options, DetectSceneParams) and s.options.target and s.options.target_model == "cloud"
           for s in specs):
        return
    mappers = [s for s in specs if isinstance(s.options, MapStrokesParams)]
    if not mappers:
        return
    try:
        mesh, T = nominal_target(tree_file.scene.target)
    except DrawbotError:
        return  # the scene reports its own mesh problems
    for spec in mappers:
        try:
            map_artwork(spec.options, tree_file.scene, mesh, T)
        except MappingError as exc:
            mark = spec.mark
            raise ConfigError(f"MapStrokes cannot map the artwork on the target: {exc}",
                              file=mark.file if mark else None, line=mark.line if mark else None,
                              col=mark.col if mark else None, key_path=f"{spec.key_path}.{spec.skill}") from exc
