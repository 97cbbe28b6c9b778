tree: event1
doc: >
  Pick 'n sort (all levels): clear the positive half-plane, large blocks to the arm's right (+x) and
  small blocks to its left (-x), all in the negative half-plane. Stacked blocks (level 3) are taken from
  the top of the stack. A grasp that misses re-detects and tries again.
params:
  strategy: seed
root:
  sequence:
    - calibrate: {}
    - while:
        condition:
          sequence:
            - detect: {}
            - blocks_remaining: {where: {region: positive_half}}
        child:
          sequence:
            - retry:
                attempts: 3
                child:
                  sequence:
                    - detect: {}
                    - select_block: {where: {region: positive_half}, order_by: distance, into: target}
                    - pickup: {block: $target, strategy: $strategy}
            - plan_slot: {for: $target, layout: {by_size: {}}, into: slot}
            - place: {at: $slot, strategy: $strategy}
