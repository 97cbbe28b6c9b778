tree: pairs
doc: >
  Colour pairs (armbt/events/pairs.py): every block from the positive half-plane to the negative one,
  beside the other block of its colour. The first of a colour goes to a free spot with room for its
  partner, the second beside it. A grasp that misses looks again and retries (3 attempts per block).
params:
  strategy: adaptive
goal: {event: pairs}   # scored by the event's rules (armbt.events.pairs)
root:
  sequence:
    - calibrate: {}
    - detect: {}
    - while:   # every block not yet beside its partner that is still to be moved
        condition:
          blocks_remaining: {where: {misplaced: {colour_pairs: {}}, half_plane: positive}}
        child:
          sequence:
            - retry:
                attempts: 3
                child:
                  selector:
                    - sequence:
                        - select_block: {where: {misplaced: {colour_pairs: {}}, half_plane: positive},
                                         order_by: distance, pickable: true, strategy: $strategy, into: target}
                        - pickup: {block: $target, strategy: $strategy}
                    - force_failure:
                        detect: {}        # missed: look again before the next attempt
            - plan_slot: {for: $target, layout: {colour_pairs: {}}, placeable: true, strategy: $strategy,
                          into: slot}
            - place: {at: $slot, strategy: $strategy}
            - detect: {}
    - selector:   # the goal as the camera sees it: never SUCCESS with it unmet -- and looked at again
        # before it is declared unmet (one frame's noise once read a placed block as a distractor)
        - goal_met: {layout: {colour_pairs: {}}}
        - sequence:
            - detect: {}
            - goal_met: {layout: {colour_pairs: {}}}
