name: impedance_on
description: >
  Impedance on (ablation): a star on the cylinder, which is 3 mm further away than perception saw it.
include:
  - ../common/draw_cycle.yaml
scene:
  target: {shape: cylinder, radius: 40mm, height: 100mm, position: [0.55, -0.12]}
faults:
  grasp: {axial: 2mm, tilt: 2deg}
  target: {offset: [2.93mm, -0.64mm, 0mm], when: first_grasp}   # 3 mm away from the robot, after perception looked
run:
  max_sim_time: 400s
tree:
  sequence:
    name: impedance_on
    memory: true
    children:
      - MoveToJoints: {name: home}
      - DetectScene: {}
      - MapStrokes: {artwork: star, size: 35mm, height: 70mm, pens: [blue]}
      - subtree: draw_cycle
        with: {pen: blue}
      - MoveToJoints: {name: home}
