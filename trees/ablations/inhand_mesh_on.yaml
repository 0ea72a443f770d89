name: inhand_mesh_on
description: >
  In-hand estimation on (ablation): a circle on the cylinder, mesh model, under the default grasp displacement.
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
    name: inhand_mesh_on
    memory: true
    children:
      - MoveToJoints: {name: home}
      - DetectScene: {}
      - MapStrokes: {artwork: circle, size: 30mm, height: 55mm, pens: [black]}
      - subtree: draw_cycle
        with: {pen: black}
      - MoveToJoints: {name: home}
