name: multi_pen_2x
description: >
  multi_pen's job under twice its faults: the pen sits further off in the grasp, the
  target moves when the first pen is grasped, and the camera is off its nominal pose.
  The same tree as trees/multi_pen.yaml.
include:
  - ../common/draw_cycle.yaml
scene:
  target: {shape: cylinder, radius: 40mm, height: 100mm, position: [0.55, -0.12]}
faults:
  grasp: {axial: 4mm, tilt: 4deg}
  target: {offset: [3mm, -2mm, 0mm], yaw: 2deg, when: first_grasp}
  camera: {offset: [2mm, 1mm, 0mm], rotation: [0.3deg, 0.3deg, 0deg]}
run:
  max_sim_time: 600s
tree:
  sequence:
    name: multi-pen drawing
    memory: true
    children:
      - MoveToJoints: {name: home}
      - CalibrateCamera: {}
      - DetectScene: {}
      - MapStrokes: {artwork: text, text: DRAW, size: 60mm, height: 50mm, pens: [red, green, blue, black]}
      - subtree: draw_cycle     # D
        with: {pen: red}
      - subtree: draw_cycle     # R
        with: {pen: green}
      - subtree: draw_cycle     # A
        with: {pen: blue}
      - subtree: draw_cycle     # W
        with: {pen: black}
      - MoveToJoints: {name: home}
