name: inhand_cloud_on
description: >
  In-hand estimation on (ablation): a circle on the cylinder, scanned point cloud.
include:
  - ../common/draw_cycle.yaml
scene:
  # A cylinder on its side, across the robot's view (the paper's captured cylinder): the
  # overhead scanner sees the curved side that is drawn on.
  target: {shape: cylinder, lying: true, radius: 40mm, height: 100mm, position: [0.55, -0.12], yaw: 77.7deg}
faults:
  grasp: {axial: 2mm, tilt: 2deg}
run:
  max_sim_time: 400s
tree:
  sequence:
    name: inhand_cloud_on
    memory: true
    children:
      - MoveToJoints: {name: home}
      - DetectScene: {target_model: cloud}
      - MapStrokes: {artwork: circle, size: 30mm, height: 70mm, pens: [black]}
      - subtree: draw_cycle
        with: {pen: black}
      - MoveToJoints: {name: home}
