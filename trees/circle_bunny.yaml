name: circle_bunny
description: >
  A circle on the Stanford bunny (mesh model).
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
    name: circle_bunny
    memory: true
    children:
      - MoveToJoints: {name: home}
      - DetectScene: {}
      - MapStrokes: {artwork: circle, size: 25mm, height: 85mm, pens: [red]}
      # The default 20 mm/s over the bunny's 13 mm facets (seed 0): coverage 98.6 %,
      # force in band 98.6 %.
      # It drew at 5 mm/s while the plant's mesh contact dropped out at facet
      # edges (sim/contact_surface.py): 93.3 % and 84.9 % at 20 mm/s then.
      - subtree: draw_cycle
        with: {pen: red}
      - MoveToJoints: {name: home}
