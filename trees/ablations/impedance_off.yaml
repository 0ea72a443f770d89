name: impedance_off
description: >
  Impedance off (ablation): position control onto the believed surface (error detection off too, so the loss shows), a star on the cylinder displaced 3 mm from where perception saw it.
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
    name: impedance_off
    memory: true
    children:
      - MoveToJoints: {name: home}
      - DetectScene: {}
      - MapStrokes: {artwork: star, size: 35mm, height: 70mm, pens: [blue]}
      - subtree: draw_cycle
        with: {pen: blue, impedance: false, detect_errors: false}
      - MoveToJoints: {name: home}
