tree: event1
doc: >
  Pick 'n sort (all levels): clear the positive half-plane, large blocks to the arm's right (+x) and
  small blocks to its left (-x), all in the negative half-plane. Stacked blocks (level 3) come off the
  top of their stack first. A grasp that misses looks again and retries (3 attempts per block); a block
  knocked out of its side is sorted again.
params:
  # adaptive: only the hops the scene needs (the seed's fixed recipe takes ~5x the task-time bound, #17)
  strategy: adaptive
  line_speed: {default: 0.4, type: float, min: 0.02, max: 2.0,
               doc: "speed (m/s) of the straight segments near blocks"}
  accel: {default: 1.0, type: float, min: 0.1, max: 8.0,
          doc: "multiple of the joint acceleration limits: the aggressiveness knob (see armbt sweep)"}
  close_margin: {default: "16 mm", type: float, unit: m, min: -0.02, max: 0.04,
                 doc: "how much wider than the block the fingers still are as the arm arrives at a grasp (the close starts on the way): the other knob of armbt sweep"}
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
                        - pickup: {block: $target, strategy: $strategy, line_speed: $line_speed, accel: $accel,
                                   close_margin: $close_margin}
                    - force_failure:
                        detect: {}        # missed: look again before the next attempt
            - plan_slot: {for: $target, layout: {by_size: {gap: 0.011}}, placeable: true, strategy: $strategy,
                          into: slot}
            - place: {at: $slot, strategy: $strategy, line_speed: $line_speed, accel: $accel}
            - detect: {}
    - selector:   # the goal as the camera sees it: never SUCCESS with it unmet -- and looked at again
        # before it is declared unmet (one frame's noise once read a placed block as a distractor)
        - goal_met: {layout: {by_size: {}}}
        - sequence:
            - detect: {}
            - goal_met: {layout: {by_size: {}}}
