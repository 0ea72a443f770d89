"""A table of bad tree files: each error names file:line:col, the key path and the reason."""

from __future__ import annotations

from pathlib import Path

import pytest

from drawbot.bt.loader import load_tree_file
from drawbot.errors import ConfigError

# (id, files (the first is loaded), expected message prefix "file:line:col: key.path: reason")
CASES: list[tuple[str, dict[str, str], str]] = [
    (
        "unknown_skill",
        {
            "bad.yaml": """
            tree:
              sequence:
                memory: true
                children:
                  - Home: null
                  - selector:
                      memory: false
                      children:
                        - Pikc: {pen: red}
            """
        },
        "bad.yaml:9:15: tree.sequence.children[1].selector.children[0]: unknown skill 'Pikc' (did you mean 'Pick'?)",
    ),
    (
        "unknown_skill_no_close_match",
        {"bad.yaml": "tree:\n  Zzyzx: null\n"},
        "bad.yaml:2:3: tree: unknown skill 'Zzyzx'; known skills: Home, Pick, Script; node kinds: ",
    ),
    (
        "unknown_node_kind",
        {"bad.yaml": "tree:\n  sequnce: {memory: true, children: [{Home: null}]}\n"},
        "bad.yaml:2:3: tree: unknown node kind 'sequnce' (did you mean 'sequence'?)",
    ),
    (
        "unknown_param",
        {"bad.yaml": "tree:\n  Pick: {pen: red, lfit: 10cm}\n"},
        "bad.yaml:2:20: tree.Pick.lfit: unknown key 'lfit' (did you mean 'lift'?)",
    ),
    (
        "float_for_int",
        {"bad.yaml": "tree:\n  Pick:\n    pen: red\n    attempts: 2.5\n"},
        "bad.yaml:4:15: tree.Pick.attempts: expected an integer, got float 2.5",
    ),
    (
        "string_for_number",
        {"bad.yaml": "tree:\n  Pick:\n    pen: red\n    lift: high\n"},
        "bad.yaml:4:11: tree.Pick.lift: cannot read 'high' as a length",
    ),
    (
        "number_for_string",
        {"bad.yaml": "tree:\n  Pick: {pen: 3}\n"},
        "bad.yaml:2:15: tree.Pick.pen: expected a string, got int 3",
    ),
    (
        "bad_unit",
        {"bad.yaml": "tree:\n  Pick:\n    pen: red\n    lift: 25 parsecs\n"},
        "bad.yaml:4:11: tree.Pick.lift: unit 'parsecs' is not a length unit (known: m, cm, mm, um)",
    ),
    (
        "bad_unit_in_tuple",
        {"bad.yaml": "tree:\n  Pick: {pen: red, approach: [0, 0, 5 parsecs]}\n"},
        "bad.yaml:2:37: tree.Pick.approach[2]: unit 'parsecs' is not a length unit",
    ),
    (
        "literal_out_of_range",
        {"bad.yaml": "tree:\n  Pick: {pen: red, mode: diagonal}\n"},
        "bad.yaml:2:26: tree.Pick.mode: 'diagonal' is not one of 'top', 'side'",
    ),
    (
        "scene_literal_out_of_range",
        {"bad.yaml": "scene:\n  target:\n    shape: cube\ntree: {Home: null}\n"},
        "bad.yaml:3:12: scene.target.shape: 'cube' is not one of 'cylinder', 'box', 'sphere', 'bunny', 'mesh'",
    ),
    (
        "tuple_wrong_length",
        {"bad.yaml": "scene:\n  target:\n    size: [0.1, 0.2]\ntree: {Home: null}\n"},
        "bad.yaml:3:11: scene.target.size: expected a list of 3 values, got 2",
    ),
    (
        "missing_memory",
        {"bad.yaml": "tree:\n  sequence:\n    children:\n      - Home: null\n"},
        "bad.yaml:3:5: tree.sequence: missing required key 'memory'",
    ),
    (
        "missing_required_param",
        {"bad.yaml": "tree:\n  Pick: {lift: 1cm}\n"},
        "bad.yaml:2:9: tree.Pick: missing required key 'pen'",
    ),
    (
        "missing_required_param_null_body",
        {"bad.yaml": "tree:\n  Pick:\n"},
        "bad.yaml:2:3: tree.Pick: missing required key 'pen'",
    ),
    (
        "node_with_two_keys",
        {"bad.yaml": "tree:\n  sequence:\n  memory: true\n"},
        "bad.yaml:3:3: tree: a node has exactly one key",
    ),
    (
        "unknown_top_level_section",
        {"bad.yaml": "scnee: {}\ntree: {Home: null}\n"},
        "bad.yaml:1:1: scnee: unknown top-level key 'scnee' (did you mean 'scene'?)",
    ),
    (
        "missing_tree",
        {"bad.yaml": "name: empty\n"},
        "bad.yaml:1:1: missing 'tree'",
    ),
    (
        "duplicate_key",
        {"bad.yaml": "tree:\n  Pick:\n    pen: red\n    pen: blue\n"},
        "bad.yaml:4:5: tree.Pick.pen: duplicate key 'pen' (first given at line 3)",
    ),
    (
        "yaml_syntax_error",
        {"bad.yaml": "tree:\n  Pick: {pen: red\n  Home: null\n"},
        "bad.yaml:3:7: YAML syntax error:",
    ),
    (
        "missing_include",
        {"bad.yaml": "include:\n  - lib/nope.yaml\ntree: {Home: null}\n"},
        "bad.yaml:2:5: include[0]: included file 'lib/nope.yaml' does not exist",
    ),
    (
        "include_cycle",
        {
            "bad.yaml": "include: [lib/b.yaml]\ntree: {Home: null}\n",
            "lib/b.yaml": "include: [../bad.yaml]\n",
        },
        "lib/b.yaml:1:11: include[0]: include cycle: bad.yaml -> lib/b.yaml -> bad.yaml",
    ),
    (
        "included_file_with_tree",
        {
            "bad.yaml": "include: [lib.yaml]\ntree: {Home: null}\n",
            "lib.yaml": "tree: {Home: null}\n",
        },
        "lib.yaml:1:1: tree: an included file may not define 'tree'",
    ),
    (
        "subtree_recursion",
        {
            "bad.yaml": """
            subtrees:
              outer:
                root: {subtree: inner}
              inner:
                root:
                  sequence:
                    memory: true
                    children:
                      - subtree: outer
            tree: {subtree: outer}
            """
        },
        "bad.yaml:9:22: subtrees.inner.root.sequence.children[0].subtree: subtree recursion: outer -> inner -> outer",
    ),
    (
        "unknown_subtree",
        {
            "bad.yaml": """
            subtrees:
              pen_cycle:
                root: {Home: null}
            tree:
              subtree: pen_cycel
            """
        },
        "bad.yaml:5:12: tree.subtree: unknown subtree 'pen_cycel' (did you mean 'pen_cycle'?)",
    ),
    (
        "unknown_subtree_argument",
        {
            "bad.yaml": """
            subtrees:
              pen_cycle:
                params: {pen: null}
                root: {Pick: {pen: $pen}}
            tree:
              subtree: pen_cycle
              with: {pne: red}
            """
        },
        "bad.yaml:7:10: tree.with.pne: subtree 'pen_cycle' has no parameter 'pne' (did you mean 'pen'?)",
    ),
    (
        "missing_subtree_argument",
        {
            "bad.yaml": """
            subtrees:
              pen_cycle:
                params: {pen: null, lift: 5cm}
                root: {Pick: {pen: $pen, lift: $lift}}
            tree:
              subtree: pen_cycle
              with: {lift: 1cm}
            """
        },
        "bad.yaml:6:12: tree: subtree 'pen_cycle' needs argument 'pen' (declared without default at bad.yaml:2:3)",
    ),
    (
        "unknown_parameter_reference",
        {
            "bad.yaml": """
            subtrees:
              pen_cycle:
                params: {pen: null}
                root: {Pick: {pen: "${colour}"}}
            tree: {subtree: pen_cycle, with: {pen: red}}
            """
        },
        "bad.yaml:4:24: subtrees.pen_cycle.root.Pick.pen: '${colour}' refers to no parameter of subtree 'pen_cycle'",
    ),
    (
        "bad_argument_type_reported_at_use_site",
        {
            "bad.yaml": "include: [lib.yaml]\ntree:\n  subtree: pen_cycle\n  with: {pen: red, lift: 3 parsecs}\n",
            "lib.yaml": "subtrees:\n  pen_cycle:\n    params: {pen: null, lift: 5cm}\n    root: {Pick: {pen: $pen, lift: $lift}}\n",
        },
        "bad.yaml:4:26: subtrees.pen_cycle.root.Pick.lift: unit 'parsecs' is not a length unit",
    ),
    (
        "error_in_unused_subtree",
        {
            "bad.yaml": "subtrees:\n  spare:\n    root: {Pikc: null}\ntree: {Home: null}\n",
        },
        "bad.yaml:3:12: subtrees.spare.root: unknown skill 'Pikc' (did you mean 'Pick'?)",
    ),
    (
        "retry_without_child",
        {"bad.yaml": "tree:\n  retry: {num_failures: 3}\n"},
        "bad.yaml:2:10: tree.retry: missing required key 'child'",
    ),
    (
        "parallel_bad_policy",
        {"bad.yaml": "tree:\n  parallel:\n    policy: all\n    children: [{Home: null}]\n"},
        "bad.yaml:3:13: tree.parallel.policy: 'all' is not one of 'success_on_all', 'success_on_one'",
    ),
    (
        "synchronise_with_success_on_one",
        {
            "bad.yaml": "tree:\n  parallel:\n    policy: success_on_one\n    synchronise: true\n    children: [{Home: null}]\n"
        },
        "bad.yaml:3:5: tree.parallel: 'synchronise' applies only to policy success_on_all",
    ),
    (
        "retry_zero_failures",
        {"bad.yaml": "tree:\n  retry: {num_failures: 0, child: {Home: null}}\n"},
        "bad.yaml:2:10: tree.retry: num_failures must be at least 1",
    ),
    (
        "timeout_bad_unit",
        {"bad.yaml": "tree:\n  timeout: {duration: 5mm, child: {Home: null}}\n"},
        "bad.yaml:2:23: tree.timeout.duration: unit 'mm' is not a time unit",
    ),
    (
        "empty_children",
        {"bad.yaml": "tree:\n  selector: {memory: true, children: []}\n"},
        "bad.yaml:2:38: tree.selector.children: a selector needs at least one child",
    ),
    (
        "children_not_a_list",
        {"bad.yaml": "tree:\n  sequence: {memory: true, children: {Home: null}}\n"},
        "bad.yaml:2:38: tree.sequence.children: expected a list of nodes, got a mapping",
    ),
    (
        "list_argument_for_string_param",
        {
            "bad.yaml": """
            subtrees:
              s: {params: {p: null}, root: {Pick: {pen: $p}}}
            tree: {subtree: s, with: {p: [a, b]}}
            """
        },
        "bad.yaml:3:30: subtrees.s.root.Pick.pen: expected a string, got a list (in subtree 's' used at bad.yaml:3:17)",
    ),
    (
        "skill_without_params_given_params",
        {"bad.yaml": "tree:\n  Home: {speed: 3}\n"},
        "bad.yaml:2:10: tree.Home.speed: skill 'Home' takes no parameters",
    ),
]


@pytest.mark.parametrize(("files", "expected"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_tree_file_names_file_line_and_key_path(
    write, files: dict[str, str], expected: str
) -> None:  # type: ignore[no-untyped-def]
    path: Path = write(files)
    with pytest.raises(ConfigError) as info:
        load_tree_file(path)
    message = str(info.value)
    assert message.startswith(expected), message
    assert "\n" not in message


def test_missing_tree_file_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"nope\.yaml: cannot read file"):
        load_tree_file(tmp_path / "nope.yaml")


def test_a_tree_file_in_latin_1_names_the_byte_line_and_column(tmp_path: Path) -> None:
    path = tmp_path / "latin.yaml"
    path.write_bytes("name: x\ntree:\n  Pick: {pen: r\xf6d}\n".encode("latin-1"))
    with pytest.raises(ConfigError) as info:
        load_tree_file(path)
    message = str(info.value)
    assert message.startswith(f"{path}:3:16: not UTF-8 text: byte 0xf6"), message
    assert "\n" not in message


def test_a_tree_file_over_a_megabyte_is_refused_unread(tmp_path: Path) -> None:
    path = tmp_path / "huge.yaml"
    path.write_text("tree:\n  Home: null\n" + "# padding\n" * 120_000)
    with pytest.raises(ConfigError, match=r"huge\.yaml: the file is 1\.2 MB; a tree file may hold at most 1 MB"):
        load_tree_file(path)
