name: circle_cylinder_cloud
description: >
  A circle on the cylinder lying on its side, drawn on the point cloud the robot scans (no mesh
  model): detect, map onto the reconstructed scan, then the grasp loop.
include:
  - common/draw_cycle.yaml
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
    name: circle_cylinder_cloud
    memory: true
    children:
      - MoveToJoints: {name: home}
      - DetectScene: {target_model: cloud}
      - MapStrokes: {artwork: circle, size: 30mm, height: 70mm, pens: [black]}
      - subtree: draw_cycle
        with: {pen: black}
      - MoveToJoints: {name: home}
