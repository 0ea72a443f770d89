"""The contract table: every registered skill, given degenerate input, FAILs with a reason.

No exception escapes a skill, no skill claims success on input it cannot serve,
and the reason names the problem. A new skill must add its row here.
"""

from __future__ import annotations

from typing import Any

import py_trees
import pytest
from skilltest import Status, context, tick_tree

import skills  # noqa: F401  (registers every skill)
from drawbot.bt.registry import known_skills, lookup_skill
from sim.session import Session

# skill name -> (degenerate parameters, a phrase the failure must contain)
DEGENERATE: dict[str, tuple[dict[str, Any], str]] = {
    "MoveToJoints": ({"q": (0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0)}, "outside the joint limits"),
    "MoveToPose": ({"position": (2.5, 0.0, 0.3)}, "no IK solution"),
    "Gripper": ({"action": "squeeze"}, "unknown gripper action"),
    "Pick": ({"pen": "purple"}, "unknown pen 'purple'"),
    "ShowToCamera": ({"pen": "red"}, "not in the hand"),
    "CalibrateCamera": ({"views": 2}, "views (2) must be at least min_views (3)"),
    "PlacePen": ({"pen": "red"}, "holds nothing"),
    "DetectScene": ({"pens": ("purple",)}, "unknown pen 'purple'"),
    "InHandEstimate": ({"pen": "red"}, "holds nothing"),
    "MapStrokes": ({"height": 2.0}, "is outside the target"),
    "DrawWithImpedance": ({"pen": "red"}, "not in the hand"),
    "RecoverError": ({"pen": "red"}, "no drawing error"),
    "ReasonGrasps": ({"pen": "red"}, "no drawing for pen 'red'"),
    "NextGrasp": ({"pen": "red"}, "no grasp candidates for pen 'red'"),
    "InvalidateGrasp": ({"pen": "red"}, "no grasp of pen 'red' is chosen"),
    "RefineReplan": ({"pen": "red"}, "no chosen grasp of pen 'red'"),
    "HoldingPen": ({"pen": "red"}, "holding no pen"),
    "ContactError": ({"pen": "red"}, "no drawing error of 'red'"),
    "DrawingDone": ({"pen": "red"}, "'red' is not drawn to its end"),
    "GiveUpPen": ({"pen": "red"}, "nothing failed with 'red'"),
    "WithinBudget": ({"pen": "red", "budget": -1.0}, "the budget of -1 s sim for 'red' is spent"),
    "PickMissed": ({"pen": "red"}, "no pick of 'red' missed since the last re-scan"),
    "RescanPen": ({"pen": "purple"}, "unknown pen 'purple'"),
}


SESSION_ARGS = dict(seed=5)


def test_every_registered_skill_has_a_row() -> None:
    missing = sorted(set(known_skills()) - set(DEGENERATE))
    assert missing == [], f"add degenerate-input rows for: {missing}"


@pytest.mark.parametrize("name", sorted(DEGENERATE))
def test_degenerate_input_fails_with_a_reason(name: str, session: Session) -> None:
    py_trees.blackboard.Blackboard.clear()
    entry = lookup_skill(name)
    assert entry is not None
    params, phrase = DEGENERATE[name]
    behaviour = entry.cls(name=name, params=entry.params(**params))
    history = tick_tree(py_trees.composites.Sequence("seq", memory=True, children=[behaviour]),
                        context(session), max_ticks=200)
    assert history[-1][name] == Status.FAILURE
    assert phrase in behaviour.feedback_message, behaviour.feedback_message
