root:
  sequence:
    - detect: {}
    - select_block: {into: target}
    - pickup: {block: $target}
    - plan_slot: {for: $target, layout: {stak: {at: [0.15, -0.1]}}}
