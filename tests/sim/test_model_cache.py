"""The disk cache of models built from the robot: read back when the inputs are the same."""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

import pytest

from sim.model_cache import cache_dir, cached


@pytest.fixture()
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("DRAWBOT_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_built_once_then_read_back_until_the_key_or_a_source_changes(cache: Path, tmp_path: Path) -> None:
    source = tmp_path / "builder.py"
    source.write_text("v1")
    builds: list[int] = []

    def build() -> dict[str, int]:
        builds.append(1)
        return {"n": len(builds)}

    assert cache_dir() == cache
    assert cached("m", ("a", 1.0), [source], build) == {"n": 1}
    assert cached("m", ("a", 1.0), [source], build) == {"n": 1} and len(builds) == 1
    assert cached("m", ("a", 2.0), [source], build) == {"n": 2}  # another key
    source.write_text("v2")
    assert cached("m", ("a", 1.0), [source], build) == {"n": 3}  # the builder's code changed
    assert len(list(cache.glob("m-*.pkl"))) == 3 and not list(cache.glob("*.partial"))


def test_a_damaged_file_is_built_again_and_an_unwritable_folder_only_costs_time(
        cache: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    cached("m", 1, [], lambda: "first")
    (path,) = cache.glob("m-*.pkl")
    path.write_bytes(b"not a pickle")
    assert cached("m", 1, [], lambda: "again") == "again"
    assert pickle.loads(path.read_bytes()) == "again"
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("DRAWBOT_CACHE_DIR", str(blocker / "sub"))  # a folder that cannot be made
    assert cached("m", 1, [], lambda: "built") == "built"


def test_the_panda_sphere_model_from_disk_is_the_one_built(cache: Path) -> None:
    from drawbot.config.scene import FaultsConfig, SceneConfig
    from sim import sphere_model
    from sim.panda import panda_chain
    from sim.session import Session

    with Session(SceneConfig(), FaultsConfig(), seed=0) as session:
        scene = session.belief.checker.scene
        chain = panda_chain(scene.panda)
        sphere_model._MODELS.clear()
        first = sphere_model.panda_spheres(scene, chain)  # built and written
        sphere_model._MODELS.clear()
        again = sphere_model.panda_spheres(scene, chain)  # read back
        assert again is not first and len(list(cache.glob("panda_spheres-*.pkl"))) == 1
        assert pickle.dumps(again) == pickle.dumps(first)
        assert pickle.dumps(sphere_model._build_panda_spheres(scene, chain)) == pickle.dumps(first)


def test_a_visual_mesh_from_disk_is_the_one_parsed(cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import numpy as np
    import pybullet_data
    import trimesh

    from sim import belief_scene

    path = str(Path(pybullet_data.getDataPath()) / "franka_panda" / "meshes" / "visual" / "finger.obj")
    parsed: Any = trimesh.load(path, force="mesh", process=False)
    belief_scene._visual_mesh.cache_clear()
    first = belief_scene._visual_mesh(path, (1.0, 1.0, 2.0))  # parsed and written
    assert len(list(cache.glob("visual_mesh-*.pkl"))) == 1
    np.testing.assert_array_equal(first.vertices, np.asarray(parsed.vertices) * [1.0, 1.0, 2.0])
    np.testing.assert_array_equal(first.faces, np.asarray(parsed.faces))

    def no_parse(*args: object, **kwargs: object) -> None:
        raise AssertionError("parsed again")

    monkeypatch.setattr(trimesh, "load", no_parse)
    belief_scene._visual_mesh.cache_clear()
    again = belief_scene._visual_mesh(path, (1.0, 1.0, 2.0))  # read back
    np.testing.assert_array_equal(again.vertices, first.vertices)
    np.testing.assert_array_equal(again.faces, first.faces)
    belief_scene._visual_mesh.cache_clear()
