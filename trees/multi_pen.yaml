name: multi_pen
description: >
  The main job: "DRAW" on the cylinder, one pen per letter. What runs today is
  the pen-handling part of it: for each letter's pen, pick it from the rack,
  show it to the camera and return it. Detection, mapping and drawing are not
  part of this tree yet, so it draws nothing.
include:
  - common/pen_cycle.yaml
scene:
  target: {shape: cylinder, radius: 40mm, height: 100mm, position: [0.55, -0.12]}
faults:
  grasp: {axial: 2mm, tilt: 2deg}
run:
  max_sim_time: 300s
tree:
  sequence:
    name: multi-pen job (pen handling only)
    memory: true
    children:
      - MoveToJoints: {name: home}
      - subtree: pen_cycle     # letter D
        with: {pen: red}
      - subtree: pen_cycle     # letter R
        with: {pen: green}
      - subtree: pen_cycle     # letter A
        with: {pen: blue}
      - subtree: pen_cycle     # letter W
        with: {pen: black}
      - MoveToJoints: {name: home}
