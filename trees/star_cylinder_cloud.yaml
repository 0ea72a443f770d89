name: star_cylinder_cloud
description: >
  A star on the cylinder, drawn on the point cloud the robot scans (no mesh model).
include:
  - common/draw_cycle.yaml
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
    name: star_cylinder_cloud
    memory: true
    children:
      - MoveToJoints: {name: home}
      - DetectScene: {target_model: cloud}
      - MapStrokes: {artwork: star, size: 35mm, height: 70mm, pens: [blue]}
      - subtree: draw_cycle
        with: {pen: blue}
      - MoveToJoints: {name: home}
