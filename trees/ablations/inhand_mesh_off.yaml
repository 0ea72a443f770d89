name: inhand_mesh_off
description: >
  In-hand estimation off (ablation): the pen is measured in the hand but the assumed grasp is kept; a circle on the cylinder, mesh model.
include:
  - ../common/draw_cycle.yaml
scene:
  target: {shape: cylinder, radius: 40mm, height: 100mm, position: [0.55, -0.12]}
faults:
  grasp: {axial: 2mm, tilt: 2deg}
run:
  max_sim_time: 400s
tree:
  sequence:
    name: inhand_mesh_off
    memory: true
    children:
      - MoveToJoints: {name: home}
      - DetectScene: {}
      - MapStrokes: {artwork: circle, size: 30mm, height: 55mm, pens: [black]}
      - subtree: draw_cycle
        with: {pen: black, in_hand: false}
      - MoveToJoints: {name: home}
