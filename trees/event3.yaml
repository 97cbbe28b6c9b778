tree: event3
doc: >
  Line 'em up (all levels): one straight line per size in the negative half-plane, ROYGBV, large
  (+x from 90 mm) and small (-x from -90 mm) apart. Stacked inputs (level 2) are first taken apart
  onto free spots of the positive half-plane; distractors (level 3) are obstacles for every plan.
  Goal-seeking (achieve): every round looks and fixes one block not in its line, whatever moved it.
params:
  strategy: adaptive
goal: {event: event3}   # scored by the competition's rules (armbt.scoring)
root:
  sequence:
    - calibrate: {}
    - achieve:   # look, fix one discrepancy, look again, until the lines hold as seen
        child:
          if:
            condition:   # a stacked input: take its top off first
              blocks_remaining: {where: {region: positive_half, level: [1, 2, 3, 4, 5]}}
            then:
              unstack: {where: {region: positive_half}, region: positive_half, gap: "45 mm", strategy: $strategy}
            else:
              sequence:
                - selector:   # the nearest block out of line, if its place is free; else the first in ROYGBV
                    # (a block taken out of a line moves every later colour's place down one: each in turn
                    # moves into the place the one before it left); else the last. The place is chosen before
                    # the pickup
                    - sequence:
                        - select_block: {where: {misplaced: {rainbow_lines: {}}}, order_by: distance, pickable: true,
                                         strategy: $strategy, into: target}
                        - plan_slot: {for: $target, layout: {rainbow_lines: {}}, into: slot}
                    - sequence:
                        - select_block: {where: {misplaced: {rainbow_lines: {}}}, order_by: rainbow, pickable: true,
                                         strategy: $strategy, into: target}
                        - plan_slot: {for: $target, layout: {rainbow_lines: {}}, into: slot}
                    - sequence:   # a block added to a line moves every later colour's place up one: the last first
                        - select_block: {where: {misplaced: {rainbow_lines: {}}}, order_by: -rainbow, pickable: true,
                                         strategy: $strategy, into: target}
                        - plan_slot: {for: $target, layout: {rainbow_lines: {}}, into: slot}
                    - sequence:   # else the nearest whose place is free (a colour's twin may stand in its place)
                        - select_block: {where: {misplaced: {rainbow_lines: {}}}, order_by: distance, pickable: true,
                                         slot_in: {rainbow_lines: {}}, strategy: $strategy, into: target}
                        - plan_slot: {for: $target, layout: {rainbow_lines: {}}, into: slot}
                - pickup: {block: $target, strategy: $strategy}
                - place: {at: $slot, strategy: $strategy}
