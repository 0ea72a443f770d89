name: pick_place
description: >
  Pick each of the four pens from the rack in turn, show it to the depth camera
  and put it back into its slot.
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
    name: pick and place every pen
    memory: true
    children:
      - MoveToJoints: {name: home}
      - subtree: pen_cycle
        with: {pen: red}
      - subtree: pen_cycle
        with: {pen: green}
      - subtree: pen_cycle
        with: {pen: blue}
      - subtree: pen_cycle
        with: {pen: black}
      - MoveToJoints: {name: home}
