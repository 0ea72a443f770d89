"""Good tree files: every composite and decorator builds and ticks; subtrees, units, includes."""

from __future__ import annotations

import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import py_trees
import pytest
from py_trees.common import Status

from drawbot.bt.loader import build_tree, load_tree_file, register_section, unregister_section
from drawbot.bt.params import build_dataclass
from drawbot.bt.registry import quantity
from drawbot.bt.yamlnodes import compose_text
from drawbot.config.scene import SceneConfig
from drawbot.errors import ConfigError

S, F, R = Status.SUCCESS, Status.FAILURE, Status.RUNNING


def tick_statuses(root: py_trees.behaviour.Behaviour, ticks: int) -> list[Status]:
    out = []
    for _ in range(ticks):
        root.tick_once()
        out.append(root.status)
    return out


# (node YAML, root status after each tick)
NODE_CASES = [
    ("inverter: {child: {Script: {statuses: [SUCCESS]}}}", [F]),
    ("success_is_failure: {child: {Script: {statuses: [SUCCESS]}}}", [F]),
    ("failure_is_success: {child: {Script: {statuses: [FAILURE]}}}", [S]),
    ("failure_is_running: {child: {Script: {statuses: [FAILURE]}}}", [R]),
    ("running_is_failure: {child: {Script: {statuses: [RUNNING]}}}", [F]),
    ("running_is_success: {child: {Script: {statuses: [RUNNING]}}}", [S]),
    ("success_is_running: {child: {Script: {statuses: [SUCCESS]}}}", [R]),
    ("pass_through: {child: {Script: {statuses: [FAILURE]}}}", [F]),
    (
        "retry: {num_failures: 3, child: {Script: {statuses: [FAILURE, FAILURE, SUCCESS]}}}",
        [R, R, S],
    ),
    ("retry: {num_failures: 2, child: {Script: {statuses: [FAILURE]}}}", [R, F]),
    ("repeat: {num_success: 2, child: {Script: {statuses: [SUCCESS]}}}", [R, S]),
    ("one_shot: {policy: on_completion, child: {Script: {statuses: [FAILURE, SUCCESS]}}}", [F, F]),
    (
        "one_shot: {policy: on_successful_completion, child: {Script: {statuses: [FAILURE, SUCCESS]}}}",
        [F, S, S],
    ),
    ("condition: {status: SUCCESS, child: {Script: {statuses: [FAILURE, SUCCESS]}}}", [R, S]),
    ("timeout: {duration: 1 min, child: {Script: {statuses: [RUNNING]}}}", [R, R]),
    (
        "sequence: {memory: true, children: [{Script: {statuses: [RUNNING, SUCCESS]}}, {Home: null}]}",
        [R, S],
    ),
    (
        "sequence: {memory: false, children: [{Script: {statuses: [SUCCESS, FAILURE]}}, {Script: {statuses: [RUNNING]}}]}",
        [R, F],
    ),
    ("selector: {memory: true, children: [{Script: {statuses: [FAILURE]}}, {Home: null}]}", [S]),
    (
        "fallback: {memory: false, children: [{Script: {statuses: [FAILURE]}}, {Script: {statuses: [FAILURE]}}]}",
        [F],
    ),
    (
        "parallel: {policy: success_on_all, children: [{Home: null}, {Script: {statuses: [RUNNING, SUCCESS]}}]}",
        [R, S],
    ),
    (
        "parallel: {policy: success_on_one, children: [{Home: null}, {Script: {statuses: [RUNNING]}}]}",
        [S],
    ),
]


@pytest.mark.parametrize(
    ("node", "expected"),
    NODE_CASES,
    ids=[c[0].split(":")[0] + str(i) for i, c in enumerate(NODE_CASES)],
)
def test_every_composite_and_decorator_ticks_as_py_trees(
    write, node: str, expected: list[Status]
) -> None:  # type: ignore[no-untyped-def]
    root = build_tree(load_tree_file(write({"t.yaml": f"tree:\n  {node}\n"})))
    assert tick_statuses(root, len(expected)) == expected


def test_timeout_fails_after_wall_clock_duration(write) -> None:  # type: ignore[no-untyped-def]
    root = build_tree(
        load_tree_file(
            write(
                {
                    "t.yaml": "tree: {timeout: {duration: 500ms, child: {Script: {statuses: [RUNNING]}}}}\n"
                }
            )
        )
    )
    assert isinstance(root, py_trees.decorators.Timeout)
    assert root.duration == pytest.approx(0.5)
    root.tick_once()  # well within 0.5 s even on a loaded machine (2 ms was not)
    assert root.status == R
    time.sleep(0.6)
    root.tick_once()
    assert root.status == F


def test_composite_options_map_to_py_trees(write) -> None:  # type: ignore[no-untyped-def]
    path = write(
        {
            "t.yaml": """
            tree:
              sequence:
                name: top
                memory: false
                children:
                  - parallel: {name: both, policy: success_on_all, synchronise: false, children: [{Home: null}]}
                  - selector: {memory: true, children: [{Home: {name: go home}}]}
            """
        }
    )
    root = build_tree(load_tree_file(path))
    assert (root.name, root.memory) == ("top", False)
    par, sel = root.children
    assert isinstance(par.policy, py_trees.common.ParallelPolicy.SuccessOnAll)
    assert (par.name, par.policy.synchronise) == ("both", False)
    assert isinstance(sel, py_trees.composites.Selector) and sel.memory is True
    assert sel.children[0].name == "go home"


PEN_TREE = """
name: pens
description: two pens from one subtree
subtrees:
  pen_cycle:
    params: {pen: null, lift: 10cm, approach: [0, 0, 5cm]}
    root:
      sequence:
        name: "pen ${pen}"
        memory: true
        children:
          - Pick: {pen: $pen, lift: $lift, approach: $approach, name: "pick ${pen}"}
          - Home: null
tree:
  sequence:
    memory: true
    children:
      - subtree: pen_cycle
        with: {pen: red}
      - subtree: pen_cycle
        with: {pen: blue, lift: 25mm, approach: ["1cm", 0, 2mm]}
        name: blue pen
"""


def test_subtree_instances_get_their_own_parameters_in_si(write) -> None:  # type: ignore[no-untyped-def]
    tree_file = load_tree_file(write({"t.yaml": PEN_TREE}))
    assert (tree_file.name, tree_file.description) == ("pens", "two pens from one subtree")
    root = build_tree(tree_file)
    red, blue = root.children
    assert (red.name, blue.name) == ("pen red", "blue pen")
    red_pick, blue_pick = red.children[0], blue.children[0]
    assert red_pick.name == "pick red" and blue_pick.name == "pick blue"
    assert red_pick.params.pen == "red" and red_pick.params.lift == pytest.approx(0.10, abs=1e-12)
    assert blue_pick.params.pen == "blue" and blue_pick.params.lift == pytest.approx(
        0.025, abs=1e-12
    )
    assert blue_pick.params.approach == pytest.approx((0.01, 0.0, 0.002), abs=1e-12)
    assert red_pick.params.approach == pytest.approx((0.0, 0.0, 0.05), abs=1e-12)
    assert tick_statuses(root, 1) == [S]


def test_build_tree_returns_a_fresh_tree_each_call(write) -> None:  # type: ignore[no-untyped-def]
    tree_file = load_tree_file(write({"t.yaml": PEN_TREE}))
    a, b = build_tree(tree_file), build_tree(tree_file)
    ids_a = {n.id for n in a.iterate()}
    ids_b = {n.id for n in b.iterate()}
    assert len(ids_a) == len(ids_b) == 7 and not ids_a & ids_b
    a.tick_once()
    assert a.status == S and b.status == Status.INVALID


def test_nested_subtrees_pass_parameters_down(write) -> None:  # type: ignore[no-untyped-def]
    path = write(
        {
            "t.yaml": """
            subtrees:
              pick_one: {params: {p: null, n: 1}, root: {Pick: {pen: $p, attempts: $n}}}
              twice:
                params: {colour: null}
                root:
                  sequence:
                    memory: true
                    children:
                      - subtree: pick_one
                        with: {p: $colour}
                      - subtree: pick_one
                        with: {p: "light ${colour}", n: 3}
            tree: {subtree: twice, with: {colour: green}}
            """
        }
    )
    root = build_tree(load_tree_file(path))
    assert root.name == "twice"
    assert [(c.params.pen, c.params.attempts) for c in root.children] == [
        ("green", 1),
        ("light green", 3),
    ]


def test_includes_provide_subtrees_and_default_sections(write) -> None:  # type: ignore[no-untyped-def]
    path = write(
        {
            "trees/main.yaml": """
            include: [lib/pens.yaml]
            run: {max_ticks: 50}
            tree: {subtree: pen_cycle, with: {pen: black}}
            """,
            "trees/lib/pens.yaml": """
            include: [common.yaml]
            scene:
              target: {shape: sphere, radius: 4cm}
            subtrees:
              pen_cycle: {params: {pen: null}, root: {Pick: {pen: $pen}}}
            """,
            "trees/lib/common.yaml": """
            scene:
              target: {shape: box}
            run: {max_ticks: 7, max_sim_time: 2 min}
            """,
        }
    )
    tree_file = load_tree_file(path)
    assert tree_file.name == "main" and tree_file.path == Path("trees/main.yaml")
    assert tree_file.scene.target.shape == "sphere"  # pens.yaml replaces common.yaml's scene
    assert tree_file.scene.target.radius == pytest.approx(0.04, abs=1e-12)
    assert tree_file.run.max_ticks == 50 and tree_file.run.max_sim_time == 900.0  # wholesale
    assert build_tree(tree_file).params.pen == "black"


def test_scene_section_builds_nested_dataclasses_with_units(write) -> None:  # type: ignore[no-untyped-def]
    path = write(
        {
            "t.yaml": """
            scene:
              pens:
                - {name: red, colour: [1, 0, 0, 1], length: 14cm}
                - {name: blue}
              rack: {position: [40cm, 300mm], yaw: 90deg}
              camera: {width: 640, fov_y: 1.0}
            faults:
              grasp: {axial: 1.5mm, tilt: 2deg}
            tree: {Home: null}
            """
        }
    )
    tf = load_tree_file(path)
    assert [p.name for p in tf.scene.pens] == ["red", "blue"]
    assert tf.scene.pens[0].colour == (1.0, 0.0, 0.0, 1.0) and isinstance(
        tf.scene.pens[0].colour[0], float
    )
    assert tf.scene.pens[0].length == pytest.approx(0.14, abs=1e-12)
    assert tf.scene.rack.position == pytest.approx((0.40, 0.30), abs=1e-12)
    assert tf.scene.rack.yaw == pytest.approx(1.5707963, abs=1e-6)
    assert tf.scene.camera.width == 640 and tf.scene.camera.fov_y == 1.0
    assert tf.faults.grasp.axial == pytest.approx(0.0015, abs=1e-12)
    assert tf.faults.grasp.tilt == pytest.approx(0.0349066, abs=1e-6)


def test_absent_sections_are_defaults(write) -> None:  # type: ignore[no-untyped-def]
    tf = load_tree_file(write({"t.yaml": "tree: {Home: null}\n"}))
    assert tf.scene == SceneConfig() and tf.run.max_ticks == 200_000 and tf.name == "t"


@dataclass(frozen=True)
class DrawingSection:
    artwork: str
    scale: float = 1.0
    margin: float = quantity("length", 0.01)


def test_registered_section_is_built_and_unknown_before_registration(write) -> None:  # type: ignore[no-untyped-def]
    path = write({"t.yaml": "drawing: {artwork: star.svg, margin: 5mm}\ntree: {Home: null}\n"})
    with pytest.raises(ConfigError, match="unknown top-level key 'drawing'"):
        load_tree_file(path)
    register_section("drawing", DrawingSection)
    try:
        tf = load_tree_file(path)
        assert tf.sections["drawing"] == DrawingSection(artwork="star.svg", margin=0.005)
        with pytest.raises(ValueError):
            register_section("scene", DrawingSection)
    finally:
        unregister_section("drawing")


def test_optional_quantity_accepts_null_and_units(write) -> None:  # type: ignore[no-untyped-def]
    path = write(
        {
            "t.yaml": "tree:\n  sequence:\n    memory: true\n    children:\n      - Pick: {pen: a, wait: null}\n      - Pick: {pen: b, wait: 250ms}\n"
        }
    )
    a, b = build_tree(load_tree_file(path)).children
    assert a.params.wait is None and b.params.wait == pytest.approx(0.25)


def test_build_dataclass_direct_use() -> None:
    node = compose_text("target: {radius: 3cm}\nplant: {solver_iterations: 10}\n", "inline.yaml")
    scene = build_dataclass(SceneConfig, node, "inline.yaml", "scene")
    assert scene.target.radius == pytest.approx(0.03) and scene.plant.solver_iterations == 10
    with pytest.raises(
        ConfigError, match=r"^inline\.yaml:1:18: scene\.target\.radius: expected a length"
    ):
        build_dataclass(
            SceneConfig,
            compose_text("target: {radius: [1]}\n", "inline.yaml"),
            "inline.yaml",
            "scene",
        )


def test_tree_modules_import_without_pybullet() -> None:
    code = (
        "import sys; sys.modules['pybullet'] = None\n"
        "import drawbot.bt.loader, drawbot.bt.snapshots, drawbot.bt.render\n"
        "assert not [m for m in sys.modules if m.startswith(('skills', 'sim'))]\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
