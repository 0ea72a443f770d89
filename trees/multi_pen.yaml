name: multi_pen
description: >
  The main job: "DRAW" on the cylinder (mesh model), one pen per letter. Calibrate
  the camera on the robot's own hand, detect the pens and the target, map the text,
  then for each pen: pick, estimate the pen in the hand, draw its letter under
  impedance control with recovery, and put it back.
include:
  - common/draw_cycle.yaml
scene:
  target: {shape: cylinder, radius: 40mm, height: 100mm, position: [0.55, -0.12]}
faults:
  grasp: {axial: 2mm, tilt: 2deg}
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
