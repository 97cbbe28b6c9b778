tree: event1
doc: >
  Pick 'n sort (all levels): clear the positive half-plane, large blocks to the arm's right (+x) and
  small blocks to its left (-x), all in the negative half-plane. Stacked blocks (level 3) come off the
  top of their stack first. A grasp that misses looks again and retries (3 attempts per block); a block
  knocked out of its side is sorted again.
params:
  strategy: seed
goal: {event: event1}   # scored by the competition's rules (armbt.scoring)
root:
  sequence:
    - calibrate: {}
    - detect: {}
    - while:   # every block not yet sorted: the inputs, and any knocked onto the wrong side
        condition:
          blocks_remaining: {where: {misplaced: {by_size: {}}}}
        child:
          sequence:
            - retry:
                attempts: 3
                child:
                  selector:
                    - sequence:
                        - select_block: {where: {misplaced: {by_size: {}}}, order_by: distance, pickable: true,
                                         strategy: $strategy, into: target}
                        - pickup: {block: $target, strategy: $strategy}
                    - force_failure:
                        detect: {}        # missed: look again before the next attempt
            - plan_slot: {for: $target, layout: {by_size: {gap: 0.011}}, placeable: true, strategy: $strategy,
                          into: slot}
            - place: {at: $slot, strategy: $strategy}
            - detect: {}
    - goal_met: {layout: {by_size: {}}}   # the goal as the camera sees it: never SUCCESS with it unmet
