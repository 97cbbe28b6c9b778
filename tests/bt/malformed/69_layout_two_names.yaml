root:
  sequence:
    - detect: {}
    - select_block: {}
    - pickup: {block: $target}
    - plan_slot: {for: $target, layout: {by_size: {}, stack: {}}}
