name: circle_cylinder
description: >
  One pen, one circle on the cylinder (mesh model): pick the black pen, map a
  30 mm circle onto the side facing the robot, draw it under impedance
  control with error recovery, put the pen back.
scene:
  target: {shape: cylinder, radius: 40mm, height: 100mm, position: [0.55, -0.12]}
faults:
  grasp: {axial: 0mm, tilt: 0deg}
run:
  max_sim_time: 200s
tree:
  sequence:
    name: circle on the cylinder
    memory: true
    children:
      - MoveToJoints: {name: home}
      - MapStrokes: {artwork: circle, size: 30mm, height: 50mm, pens: [black]}
      - Pick: {pen: black}
      - retry:
          name: draw black (recover up to 8 times)
          num_failures: 8
          child:
            selector:
              name: draw or recover
              memory: true
              children:
                - DrawWithImpedance: {pen: black, force: 3N, speed: 20mm/s}
                - success_is_failure:
                    name: recover, then retry
                    child: {RecoverError: {pen: black}}
      - PlacePen: {pen: black}
      - MoveToJoints: {name: home}
