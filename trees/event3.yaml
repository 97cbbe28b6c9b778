tree: event3
doc: >
  Line 'em up (all levels): one straight line per size in the negative half-plane, ROYGBV, large
  (+x from 90 mm) and small (-x from -90 mm) apart. Stacked inputs (level 2) are first taken apart
  onto free spots of the positive half-plane; distractors (level 3) are obstacles for every plan.
  A grasp that misses re-detects and tries again; a block knocked out of its line is lined up again.
params:
  strategy: adaptive
goal: {event: event3}   # scored by the competition's rules (armbt.scoring)
root:
  sequence:
    - calibrate: {}
    - name: unstack the inputs
      while:
        condition:
          sequence:
            - detect: {}
            - blocks_remaining: {where: {region: positive_half, level: [1, 2, 3, 4, 5]}}
        child:
          retry:
            attempts: 3
            child:
              selector:
                - unstack: {where: {region: positive_half}, region: positive_half, gap: "45 mm",
                            strategy: $strategy}
                - sequence:
                    - {detect: {}, name: re-detect}
                    - failure: {reason: unstack failed - re-detected}
    - name: line up
      while:   # every block not yet at its line slot: the inputs, and any knocked out of a line
        condition:
          sequence:
            - detect: {}
            - blocks_remaining: {where: {misplaced: {rainbow_lines: {}}}}
        child:
          sequence:
            - retry:
                attempts: 3
                child:
                  selector:
                    - sequence:
                        - select_block: {where: {misplaced: {rainbow_lines: {}}}, order_by: distance, pickable: true,
                                         strategy: $strategy, into: target}
                        - pickup: {block: $target, strategy: $strategy}
                    - sequence:   # missed: look again, then let retry try with the new block list
                        - {detect: {}, name: re-detect}
                        - failure: {reason: grasp failed - re-detected}
            - plan_slot: {for: $target, layout: {rainbow_lines: {}}, into: slot}
            - place: {at: $slot, strategy: $strategy}
    - selector:   # the goal as the camera sees it: never SUCCESS with it unmet -- and looked at again
        # before it is declared unmet (one frame's noise once read a placed block as a distractor)
        - goal_met: {layout: {rainbow_lines: {}}}
        - sequence:
            - detect: {}
            - goal_met: {layout: {rainbow_lines: {}}}
