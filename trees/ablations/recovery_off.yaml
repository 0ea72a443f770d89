name: recovery_off
description: >
  Error detection and recovery off (ablation): a circle across the vertical edge of a box,
  traced in contact round the edge (edge lifting off), as in the paper.
include:
  - ../common/draw_cycle.yaml
scene:
  target: {shape: box, size: [100mm, 100mm, 100mm], position: [0.56, -0.12], yaw: 45deg}
faults:
  grasp: {axial: 2mm, tilt: 2deg}
run:
  max_sim_time: 400s
tree:
  sequence:
    name: recovery_off
    memory: true
    children:
      - MoveToJoints: {name: home}
      - DetectScene: {}
      - MapStrokes: {artwork: circle, size: 40mm, height: 76mm, pens: [black]}
      - subtree: draw_cycle
        with: {pen: black, detect_errors: false, edge_lift: false}
      - MoveToJoints: {name: home}
