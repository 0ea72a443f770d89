name: circle_helmet_cloud
description: >
  A circle on a helmet-like shell known only from the point cloud the robot
  scans (the paper's task (d)): detect, map onto the reconstructed scan of the
  dome's side facing the robot, then the grasp loop.
include:
  - common/draw_cycle.yaml
scene:
  target: {shape: helmet, size: [166mm, 199mm, 72mm], position: [0.55, -0.10]}
faults:
  grasp: {axial: 2mm, tilt: 2deg}
run:
  max_sim_time: 400s
tree:
  sequence:
    name: circle_helmet_cloud
    memory: true
    children:
      - MoveToJoints: {name: home}
      - DetectScene: {target_model: cloud}
      - MapStrokes: {artwork: circle, size: 30mm, height: 50mm, pens: [black]}
      - subtree: draw_cycle
        with: {pen: black}
      - MoveToJoints: {name: home}
