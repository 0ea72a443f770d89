"""The closed-loop pick and a pen lost from the rack, in small trees on a real DIRECT plant:
a pick that closes on nothing re-scans the pen's slot and picks again; a pen knocked out of
its slot is reported lost and given up while the next pen is still picked. Ground truth from
the plant, which the skills never read."""

from __future__ import annotations

import numpy as np
import py_trees
from skilltest import Status, blackboard, context, make_session, tick_tree

from drawbot.config.scene import FaultsConfig, GraspFault, SceneConfig, TargetFault
from drawbot.control.touch import TouchConfig, TouchEstimate
from drawbot.drawing.metrics import ink_metrics
from drawbot.geometry import Pose
from sim.evaluate import landed_plan, pen_placement
from sim.session import Session
from skills import keys
from skills.conditions import BudgetParams, DrawErrorParams, GiveUpPen, PickMissed, WithinBudget
from skills.detect import RescanPen, RescanPenParams
from skills.draw import DrawParams, DrawWithImpedance
from skills.mapstrokes import MapStrokes, MapStrokesParams
from skills.motion import MoveToJoints, MoveToJointsParams
from skills.pick import Pick, PickParams
from skills.place import PlacePen, PlacePenParams

Sel, Seq, D = py_trees.composites.Selector, py_trees.composites.Sequence, py_trees.decorators


def pick_or_rescan(pen: str, tries: int = 3) -> py_trees.behaviour.Behaviour:
    """trees/common/draw_cycle.yaml's pick_or_rescan subtree, built by hand."""
    rescan = Seq(f"{pen} missed", memory=True, children=[
        PickMissed(f"missed {pen}?", DrawErrorParams(pen=pen)),
        MoveToJoints(f"home for {pen}", MoveToJointsParams()),
        RescanPen(f"rescan {pen}", RescanPenParams(pen=pen))])
    attempt = Seq(f"attempt {pen}", memory=True, children=[
        WithinBudget(f"budget {pen}", BudgetParams(pen=pen)),
        Sel(f"pick or rescan {pen}", memory=True, children=[
            Pick(f"pick {pen}", PickParams(pen=pen)), D.SuccessIsFailure(f"rescan, pick again {pen}", rescan)])])
    return D.Retry(f"pick loop {pen}", attempt, num_failures=tries)


def falls(history: list[dict[str, Status]], node: str) -> int:
    """How many times ``node`` went to FAILURE."""
    return sum(1 for a, b in zip(history, history[1:], strict=False)
               if a.get(node) != Status.FAILURE and b.get(node) == Status.FAILURE) + (
        history[0].get(node) == Status.FAILURE)


def test_a_pick_that_closes_on_nothing_is_retried_after_a_rescan() -> None:
    with make_session(seed=2) as session:
        ctx = context(session)
        # The belief has the blue pen 120 mm above where it stands: the fingers close on air.
        T_true = session.plant.true_pen_pose("blue")
        session.belief.set_pen_estimate("blue", Pose(T_true.position + (0.0, 0.0, 0.12), T_true.quaternion))
        history = tick_tree(pick_or_rescan("blue"), ctx)
        assert history[-1]["pick loop blue"] == Status.SUCCESS
        assert falls(history, "pick blue") == 1  # one miss, then the pick with the re-scanned pose
        assert [h["rescan blue"] for h in history].count(Status.SUCCESS) == 1
        (miss,) = [e for e in ctx.events if e["kind"] == "pick_missed"]
        assert miss["reason"].startswith("gripper closed on nothing"), miss
        (scan,) = [e for e in ctx.events if e["kind"] == "rescan"]
        assert 110.0 < scan["moved_mm"] < 130.0, scan
        assert blackboard(keys.PICK_MISSES)["blue"]["rescanned"] is True  # type: ignore[index]
        # Ground truth: the re-scanned estimate is where the pen stood; the plant holds it now.
        assert session.belief.pen_estimates["blue"].distance_to(T_true) < 0.003
        assert session.plant.true_held_pen() == "blue"
        assert blackboard(keys.HELD_PEN) == "blue"
        assert session.plant.true_pen_pose("blue").position[2] > T_true.position[2] + 0.08


def test_a_knocked_over_pen_is_reported_lost_and_the_next_pen_is_still_picked() -> None:
    with make_session(seed=2) as session:
        ctx = context(session)
        # Red lies on the table in front of the rack: its slot is empty.
        lying = Pose((0.35, 0.30, 0.008), (0.7071068, 0.0, 0.0, 0.7071068))
        session.plant.set_pen_pose("red", lying)
        red = Sel("red: draw, or give it up", memory=True, children=[
            Seq("red pen", memory=True, children=[pick_or_rescan("red"), PlacePen("place red", PlacePenParams(pen="red"))]),
            GiveUpPen("give up red", DrawErrorParams(pen="red"))])
        green = Seq("green pen", memory=True, children=[
            pick_or_rescan("green"), PlacePen("place green", PlacePenParams(pen="green"))])
        history = tick_tree(Seq("job", memory=True, children=[red, green]), ctx)
        assert history[-1]["job"] == Status.SUCCESS
        assert history[-1]["give up red"] == Status.SUCCESS
        assert falls(history, "pick red") == 1  # one miss; once lost, no more picks of red
        assert falls(history, "rescan red") == 1
        reason = blackboard(keys.GIVEN_UP)["red"]  # type: ignore[index]
        assert reason.startswith("pen 'red' lost: a re-scan does not find it upright in its slot (pen 'red' in "
                                 "slot 0: missing"), reason
        assert "the pick before: gripper closed on nothing" in reason, reason
        (lost,) = [e for e in ctx.events if e["kind"] == "pen_lost"]
        assert lost["pen"] == "red"
        # Ground truth: red still lies where it was put (never touched again), green went back.
        assert session.plant.true_pen_pose("red").distance_to(lying) < 0.02
        assert [e["pen"] for e in ctx.events if e["kind"] == "placed"] == ["green"]
        row = next(r for r in pen_placement(session.plant) if r["pen"] == "green")
        assert not row["held"] and row["slot_pos_err_mm"] < 5.0 and row["tilt_deg"] < 5.0, row


class TouchedBefore(py_trees.behaviour.Behaviour):
    """A scripted earlier pen: writes ``/touch`` as 'red' leaves it after drawing on the target
    ``offset_m`` (3,) from the belief, read at contacts facing the robot across +-30 degrees."""

    def __init__(self, name: str, offset_m: np.ndarray, towards_robot: np.ndarray) -> None:
        super().__init__(name)
        self.offset, self.towards = offset_m, towards_robot
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.TOUCH, access=py_trees.common.Access.WRITE)

    def update(self) -> Status:
        est = TouchEstimate(TouchConfig())
        for a in np.radians(np.linspace(-30.0, 30.0, 24)):
            c, s = np.cos(a), np.sin(a)
            n = np.array([c * self.towards[0] - s * self.towards[1], s * self.towards[0] + c * self.towards[1], 0.0])
            est.add("red", [0.0] * 7, n, float(n @ self.offset))
        self.bb.set(keys.TOUCH, est.to_dict())
        return Status.SUCCESS


def test_a_target_moved_after_perception_corrects_the_next_pens_first_stroke() -> None:
    """The target stands 3 mm aside (across the robot's view) from where the belief has it; an
    earlier pen found that by touch. The next pen's drawing is shifted from its first point on:
    no probing, its first stroke inked where planned on the object. Unshifted it would land
    1.4-3 mm across the surface."""
    c = np.array(SceneConfig().target.position)
    towards = -c / np.linalg.norm(c)
    aside = 0.003 * np.array([-towards[1], towards[0], 0.0])
    faults = FaultsConfig(grasp=GraspFault(axial=0.0, tilt=0.0), target=TargetFault(offset=tuple(aside), when="start"))
    with Session(SceneConfig(), faults, seed=2) as session:
        ctx = context(session)
        draw = DrawWithImpedance("draw black", DrawParams(pen="black"))
        root = Seq("job", memory=True, children=[
            MapStrokes("map", MapStrokesParams(artwork="circle", size=0.03, height=0.05, pens=("black",))),
            TouchedBefore("red drew before", aside, towards), Pick("pick black", PickParams(pen="black")), draw])
        history = tick_tree(root, ctx)
        assert history[-1]["job"] == Status.SUCCESS
        assert not [e for e in ctx.events if e["kind"] == "probe_failed" or e.get("after") == "probe"]
        # Ground truth: the first stroke's ink on the object, against the plan there, from its start.
        plan = blackboard(keys.DRAWING)["black"]  # type: ignore[index]
        ink = session.plant.ink.traces["black"].array()
        first = ink[:40]
        m = ink_metrics(plan.points_surface()[:1], first)
        assert m.mean_dev_mm < 0.5 and m.max_dev_mm < 1.0, (m.mean_dev_mm, m.max_dev_mm)
        whole = ink_metrics(plan.points_surface(), ink)
        assert whole.coverage >= 0.98, whole.coverage
        unshifted = ink_metrics(landed_plan(session.plant, [s.points_m for s in plan.strokes],
                                            [s.normals for s in plan.strokes]), ink)
        assert unshifted.coverage < 0.8, unshifted.coverage  # the shift is what put it there
