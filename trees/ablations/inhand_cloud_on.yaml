name: inhand_cloud_on
description: >
  In-hand estimation on (ablation): a circle on the cylinder, scanned point cloud.
include:
  - ../common/draw_cycle.yaml
scene:
  # The scanner looks at the target's side facing the robot (from above the robot's
  # shoulder), so the cloud holds the surface that is drawn on.
  camera: {position: [0.20, -0.10, 0.75], look_at: [0.50, 0.00, 0.05]}
  target: {shape: cylinder, radius: 40mm, height: 100mm, position: [0.55, -0.12]}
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
      - MapStrokes: {artwork: circle, size: 30mm, height: 65mm, pens: [black]}
      - subtree: draw_cycle
        with: {pen: black}
      - MoveToJoints: {name: home}
