name: star_bunny
description: >
  A star on the Stanford bunny (mesh model).
include:
  - common/draw_cycle.yaml
scene:
  target: {shape: bunny, scale: 1.0, position: [0.55, -0.12]}
faults:
  grasp: {axial: 2mm, tilt: 2deg}
run:
  max_sim_time: 400s
tree:
  sequence:
    name: star_bunny
    memory: true
    children:
      - MoveToJoints: {name: home}
      - DetectScene: {}
      - MapStrokes: {artwork: star, size: 25mm, height: 85mm, pens: [green]}
      # 5 mm/s: the bunny's 13 mm facets fold by up to 30 deg; faster, the tip
      # bounced off the folds (coverage 91.8 % at the default 20 mm/s, 98.9 % at 5 mm/s, seed 0).
      - subtree: draw_cycle
        with: {pen: green, speed: 5mm/s}
      - MoveToJoints: {name: home}
