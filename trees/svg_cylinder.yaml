name: svg_cylinder
description: >
  Artwork from an SVG file (trees/art/wave.svg): one pen per Inkscape layer.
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
    name: svg_cylinder
    memory: true
    children:
      - MoveToJoints: {name: home}
      - DetectScene: {}
      - MapStrokes: {artwork: svg, svg: art/wave.svg, size: 50mm, height: 50mm, pens: [blue, red]}
      - subtree: draw_cycle
        with: {pen: blue}
      - subtree: draw_cycle
        with: {pen: red}
      - MoveToJoints: {name: home}
