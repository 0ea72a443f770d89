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
      # The default 20 mm/s over the bunny's 13 mm facets (seed 0): coverage 99.2 %,
      # force in band 99.7 %.
      # It drew at 5 mm/s while the plant's mesh contact dropped out at facet
      # edges (sim/contact_surface.py): 91.8 % and 83.6 % at 20 mm/s then.
      - subtree: draw_cycle
        with: {pen: green}
      - MoveToJoints: {name: home}
