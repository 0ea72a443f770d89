name: circle_cylinder
description: >
  One pen, one circle on the cylinder (mesh model): pick the black pen, map a
  30 mm circle onto the side facing the robot, draw it under impedance
  control with error recovery, put the pen back. A drawing that fails beyond
  recovery puts the pen back and gives it up, naming the reason.
include: [common/draw_cycle.yaml]   # for put_back_if_held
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
      - selector:
          name: draw black, or give it up
          memory: true
          children:
            - sequence:
                name: draw black
                memory: true
                children:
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
                            - inverter:
                                name: "leave the loop on an error lifting cannot mend"
                                child: {ContactError: {pen: black}}
                            - success_is_failure:
                                name: recover, then retry
                                child: {RecoverError: {pen: black}}
                  - DrawingDone: {pen: black}
                  - PlacePen: {pen: black}
            - sequence:
                name: "give up black: put it back"
                memory: true
                children:
                  - subtree: put_back_if_held
                    with: {pen: black}
                  - GiveUpPen: {pen: black}
      - MoveToJoints: {name: home}
