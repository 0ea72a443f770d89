# One pen's part of a drawing job: the paper's loop over grasp candidates.
#
# Reason which annotated grasps work at the pick, an inspection pose and every
# drawing pose; then try them in turn: pick with the next grasp, estimate how
# the pen really sits in the hand, refine the drawing for it and re-plan, draw
# under impedance control (skipping a point on an error, re-estimating the pen
# in the hand when skipping does not help), put the pen back. When refine/replan
# has no solution or drawing fails beyond recovery, the grasp is invalidated,
# the pen is put back if it is held, and the next candidate is tried; drawing
# resumes where it stopped, never from the start of a stroke. Before a pen goes back
# it is looked at once more: a pen that slid in the grip while drawing is put back
# where it really is in the hand. A pen whose layer cannot be drawn (no grasp, no plan, a
# pick that fails) is put back when held and given up: the tree goes on with the next pen,
# and the run fails naming the pen and the reason. The drawing loop recovers only from a
# contact error: a drawing that cannot be planned leaves it at once (it is not retried as if
# lifting could mend it), and DrawingDone then fails with the reason. Each pen has a budget
# of sim time: once spent, no more recoveries, grasps or picks (WithinBudget), so a pen that
# keeps failing is put back and given up long before the run's sim-time limit. A pick the hand
# feels fail re-scans the pen's slot and picks again; a pen knocked out of its slot is lost and
# given up (pick_or_rescan).
subtrees:
  draw_cycle:
    params:
      pen: null            # required
      force: 3N
      speed: 20mm/s
      grasps: 4            # grasp candidates to try before giving up on the pen
      in_hand: true        # apply the in-hand estimate (false: an ablation)
      impedance: true      # force control along the normal (false: position only)
      detect_errors: true  # error detection and recovery (false: an ablation)
      edge_lift: true      # lift the pen over sharp edges instead of turning it in contact
      localize: true       # shift the drawing by the target's offset found by touch
      budget: 120s         # sim time for this pen: past it, no more recoveries or grasps
      max_lean: 30deg      # where no roll along the normal works, the pen may lean this far off it
    root:
      selector:
        name: "${pen}: draw its layer, or give it up and go on"
        memory: true
        children:
          - sequence:
              name: "${pen} pen"
              memory: true
              children:
                - selector:
                    name: "${pen}: common grasps, else a ranked pick"
                    memory: true
                    children:
                      - sequence:
                          name: "${pen}: the loop over common grasps"
                          memory: true
                          children:
                            - ReasonGrasps: {pen: $pen}
                            - retry:
                                name: "grasp candidates of ${pen} (up to ${grasps})"
                                num_failures: $grasps
                                child:
                                  sequence:
                                    name: "next grasp of ${pen}"
                                    memory: true
                                    children:
                                      - WithinBudget: {pen: $pen, budget: $budget}
                                      - NextGrasp: {pen: $pen}
                                      - selector:
                                          name: "draw with it, or invalidate it"
                                          memory: true
                                          children:
                                            - sequence:
                                                name: "draw ${pen} with this grasp"
                                                memory: true
                                                children:
                                                  - subtree: pick_or_rescan
                                                    with: {pen: $pen, budget: $budget}
                                                  - selector:
                                                      name: "in-hand estimate (two poses)"
                                                      memory: true
                                                      children:
                                                        - InHandEstimate: {pen: $pen, pose: 0, apply: $in_hand}
                                                        - InHandEstimate: {pen: $pen, pose: 1, apply: $in_hand}
                                                  - RefineReplan: {pen: $pen, tip_speed: $speed, max_lean: $max_lean}
                                                  - retry:
                                                      name: "draw ${pen} (recover up to 12 times)"
                                                      num_failures: 12
                                                      child:
                                                        selector:
                                                          name: draw, or recover
                                                          memory: true
                                                          children:
                                                            - DrawWithImpedance: {pen: $pen, force: $force, speed: $speed, impedance: $impedance, detect_errors: $detect_errors, lift_at_edges: $edge_lift, localize: $localize, max_lean: $max_lean}
                                                            - inverter:
                                                                name: "leave the loop on an error lifting cannot mend, or past the budget"
                                                                child:
                                                                  sequence:
                                                                    name: "a contact error, within the budget"
                                                                    memory: true
                                                                    children:
                                                                      - ContactError: {pen: $pen}
                                                                      - WithinBudget: {pen: $pen, budget: $budget}
                                                            - success_is_failure:
                                                                name: "recover, then draw on"
                                                                child:
                                                                  selector:
                                                                    name: "skip the point, or re-estimate"
                                                                    memory: true
                                                                    children:
                                                                      - RecoverError: {pen: $pen}
                                                                      - sequence:
                                                                          name: "re-estimate in the hand and refine"
                                                                          memory: true
                                                                          children:
                                                                            - InHandEstimate: {pen: $pen, pose: 0, apply: $in_hand, max_tip_correction: 40mm, max_axis_correction: 30deg}
                                                                            - RefineReplan: {pen: $pen, tip_speed: $speed, max_lean: $max_lean}
                                                  - DrawingDone: {pen: $pen}
                                                  - subtree: check_and_put_back
                                                    with: {pen: $pen, in_hand: $in_hand}
                                            - success_is_failure:
                                                name: "invalidate the grasp, try the next"
                                                child:
                                                  sequence:
                                                    name: "invalidate ${pen}'s grasp, put it back"
                                                    memory: true
                                                    children:
                                                      - InvalidateGrasp: {pen: $pen}
                                                      - subtree: put_back_if_held
                                                        with: {pen: $pen}
                      - sequence:
                          name: "${pen}: no common grasp left: ranked pick, roll chosen per stroke"
                          memory: true
                          children:
                            - subtree: put_back_if_held
                              with: {pen: $pen}
                            - subtree: pick_or_rescan
                              with: {pen: $pen, budget: $budget, use_choice: false}
                            - selector:
                                name: "in-hand estimate of ${pen} (two poses)"
                                memory: true
                                children:
                                  - InHandEstimate: {pen: $pen, pose: 0, apply: $in_hand}
                                  - InHandEstimate: {pen: $pen, pose: 1, apply: $in_hand}
                            - retry:
                                name: "draw ${pen}, roll per stroke (recover up to 12 times)"
                                num_failures: 12
                                child:
                                  selector:
                                    name: draw, or recover and skip
                                    memory: true
                                    children:
                                      - DrawWithImpedance: {pen: $pen, force: $force, speed: $speed, impedance: $impedance, detect_errors: $detect_errors, lift_at_edges: $edge_lift, localize: $localize, use_refined: false, max_lean: $max_lean}
                                      - inverter:
                                          name: "leave the loop on an error lifting cannot mend, or past the budget"
                                          child:
                                            sequence:
                                              name: "a contact error, within the budget"
                                              memory: true
                                              children:
                                                - ContactError: {pen: $pen}
                                                - WithinBudget: {pen: $pen, budget: $budget}
                                      - success_is_failure:
                                          name: "recover, then draw on"
                                          child:
                                            selector:
                                              name: "skip the point, or re-estimate ${pen} in the hand"
                                              memory: true
                                              children:
                                                - RecoverError: {pen: $pen}
                                                - InHandEstimate: {pen: $pen, pose: 0, apply: $in_hand, max_tip_correction: 40mm, max_axis_correction: 30deg}
                            - DrawingDone: {pen: $pen}
                            - subtree: check_and_put_back
                              with: {pen: $pen, in_hand: $in_hand}
          - sequence:
              name: "give up ${pen}: put it back, go on with the next pen"
              memory: true
              children:
                - subtree: put_back_if_held
                  with: {pen: $pen}
                - GiveUpPen: {pen: $pen}

  # A pick the hand feels fail (the fingers close on nothing, the pen is lost while lifting)
  # looks at the pen's slot again from home and picks with the new estimate; a pen the
  # re-scan does not find upright in its slot is lost: WithinBudget then fails for it, so
  # no more picks or grasps are tried and the pen is given up with that reason.
  pick_or_rescan:
    params:
      pen: null
      use_choice: true     # the grasp NextGrasp chose (false: the best feasible grasp)
      tries: 3
      budget: 120s
    root:
      retry:
        name: "pick ${pen}, re-scanning its slot after a miss (${tries} tries)"
        num_failures: $tries
        child:
          sequence:
            name: "pick ${pen} while it is worth it"
            memory: true
            children:
              - WithinBudget: {pen: $pen, budget: $budget}
              - selector:
                  name: "pick ${pen}, or re-scan after a miss"
                  memory: true
                  children:
                    - Pick: {pen: $pen, use_choice: $use_choice}
                    - success_is_failure:
                        name: "re-scan ${pen}'s slot, then pick again"
                        child:
                          sequence:
                            name: "${pen} missed: look at the rack again"
                            memory: true
                            children:
                              - PickMissed: {pen: $pen}
                              - MoveToJoints: {name: "out of the camera's view"}
                              - RescanPen: {pen: $pen}

  # A pen slid in the grip while drawing is put back where it really is in the hand.
  check_and_put_back:
    params:
      pen: null
      in_hand: true
    root:
      sequence:
        name: "check ${pen} in the hand, put it back"
        memory: true
        children:
          - failure_is_success:
              name: "check ${pen} in the hand before putting it back"
              child: {InHandEstimate: {pen: $pen, pose: 0, apply: $in_hand, max_tip_correction: 40mm, max_axis_correction: 30deg}}
          - MoveToJoints: {name: "clear of the target"}
          - PlacePen: {pen: $pen}

  put_back_if_held:
    params:
      pen: null
    root:
      selector:
        name: "put ${pen} back if held"
        memory: true
        children:
          - inverter:
              child: {HoldingPen: {pen: $pen}}
          - sequence:
              name: "put ${pen} back"
              memory: true
              children:
                - MoveToJoints: {name: "clear of the target"}
                - PlacePen: {pen: $pen}
