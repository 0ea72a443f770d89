name: face_cylinder
description: >
  A Peppa-like face of several small primitives in three colours on the cylinder.
include:
  - common/draw_cycle.yaml
scene:
  target: {shape: cylinder, radius: 40mm, height: 100mm, position: [0.55, -0.12]}
faults:
  grasp: {axial: 2mm, tilt: 2deg}
run:
  max_sim_time: 400s
tree:
  sequence:
    name: face_cylinder
    memory: true
    children:
      - MoveToJoints: {name: home}
      - DetectScene: {}
      - MapStrokes: {artwork: face, size: 40mm, height: 50mm, pens: [red, black, blue]}
      - subtree: draw_cycle
        with: {pen: red}
      - subtree: draw_cycle
        with: {pen: black}
      - subtree: draw_cycle
        with: {pen: blue}
      - MoveToJoints: {name: home}
