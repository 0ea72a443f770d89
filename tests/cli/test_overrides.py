"""--set KEY=VALUE: values of a tree file replaced from the command line, validated like the file."""

from __future__ import annotations

from pathlib import Path

import pytest

import skills  # noqa: F401  (registers the skills the trees name)
from drawbot.bt.loader import load_tree_file
from drawbot.bt.overrides import Override
from drawbot.errors import ConfigError

ROOT = Path(__file__).resolve().parents[2]
TREE = ROOT / "trees" / "circle_cylinder.yaml"


def load(*pairs: str):  # noqa: ANN201
    return load_tree_file(TREE, tuple(Override.parse(p) for p in pairs))


def test_overrides_replace_values_in_sections_and_the_tree() -> None:
    tf = load("scene.target.radius=45mm", "faults.camera.offset=[2mm, 1mm, 0mm]", "run.max_sim_time=300s",
              "faults.grasp={axial: 4mm}", "tree.sequence.children[1].MapStrokes.size=40mm", "name=renamed")
    assert tf.scene.target.radius == pytest.approx(0.045)
    assert tf.faults.camera.offset == pytest.approx((0.002, 0.001, 0.0))
    assert tf.run.max_sim_time == 300.0
    assert tf.faults.grasp.axial == pytest.approx(0.004) and tf.faults.grasp.tilt == pytest.approx(0.035)
    (mapper,) = [s for s in tf.root.walk() if s.skill == "MapStrokes"]
    assert mapper.options.size == pytest.approx(0.040)
    assert tf.name == "renamed"
    assert [o.as_dict() for o in tf.overrides][0] == {"key": "scene.target.radius", "value": "45mm"}
    # The file itself is untouched: loading it again gives its own values.
    assert load_tree_file(TREE).scene.target.radius == pytest.approx(0.040)


def test_an_override_creates_the_mappings_it_needs() -> None:
    tf = load("scene.camera.depth_noise_sigma=1mm", "faults.contact.tip_friction=0.5")
    assert tf.scene.camera.depth_noise_sigma == pytest.approx(0.001)
    assert tf.faults.contact.tip_friction == 0.5


@pytest.mark.parametrize(("pair", "message"), [
    ("scene.target.radus=45mm", "--set scene.target.radus=45mm: scene.target.radus: unknown key 'radus' "
                                "(did you mean 'radius'?)"),
    ("scene.target.radius=45", "--set scene.target.radius=45: scene.target.radius: 45 m is over the limit of "
                               "500 mm for a target's radius"),
    ("scene.target.radius=5 parsecs", "scene.target.radius: unit 'parsecs' is not a length unit"),
    ("faults.camera.offset=[2mm,1mm]", "faults.camera.offset: expected a list of 3 values, got 2"),
    ("tree.sequence.children[9].MapStrokes.size=40mm", "tree.sequence.children[9]: no item [9]: the list has 4"),
    ("scen.target.radius=1mm", "unknown top-level key 'scen' (did you mean 'scene'?)"),
    ("tree.sequence.children[1].MapStrokes.pens=[purple]", "no pen 'purple' in the rack"),
    ("subtrees.put_back_if_held=1", "'subtrees' cannot be set from the command line"),
    ("tree.sequence.children[0].MapStrokes.size=40mm",
     "tree.sequence.children[0]: item [0] is a 'MoveToJoints' node, not 'MapStrokes'; 'MapStrokes' is item [1]"),
])
def test_a_bad_override_is_one_line_naming_it_and_the_key_path(pair: str, message: str) -> None:
    with pytest.raises(ConfigError) as err:
        load(pair)
    assert message in str(err.value)
    assert str(err.value).startswith(f"--set {pair}: "), str(err.value)


@pytest.mark.parametrize("argument", ["nonsense", "=3", "a..b=1", "a[x]=2"])
def test_a_malformed_argument(argument: str) -> None:
    with pytest.raises(ConfigError, match="expected KEY=VALUE|is not a key path"):
        Override.parse(argument)
