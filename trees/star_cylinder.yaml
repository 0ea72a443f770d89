name: star_cylinder
description: >
  A star on the cylinder (mesh model).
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
    name: star_cylinder
    memory: true
    children:
      - MoveToJoints: {name: home}
      - DetectScene: {}
      - MapStrokes: {artwork: star, size: 35mm, height: 70mm, pens: [blue]}
      - subtree: draw_cycle
        with: {pen: blue}
      - MoveToJoints: {name: home}
