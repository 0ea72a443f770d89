# One pen's part of a drawing job: pick, estimate how it sits in the hand,
# draw its strokes (recovering from errors), put it back.
subtrees:
  draw_cycle:
    params:
      pen: null            # required
      force: 3N
      speed: 20mm/s
    root:
      sequence:
        name: "${pen} pen"
        memory: true
        children:
          - retry:
              name: "pick ${pen} (2 tries)"
              num_failures: 2
              child:
                Pick: {pen: $pen}
          - selector:
              name: "in-hand estimate (two poses)"
              memory: true
              children:
                - InHandEstimate: {pen: $pen, pose: 0}
                - InHandEstimate: {pen: $pen, pose: 1}
          - retry:
              name: "draw ${pen} (recover up to 8 times)"
              num_failures: 8
              child:
                selector:
                  name: draw or recover
                  memory: true
                  children:
                    - DrawWithImpedance: {pen: $pen, force: $force, speed: $speed}
                    - success_is_failure:
                        name: recover, then retry
                        child: {RecoverError: {pen: $pen}}
          - MoveToJoints: {name: "clear of the target"}
          - PlacePen: {pen: $pen}
