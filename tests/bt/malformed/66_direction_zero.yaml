root:
  sequence:
    - detect: {}
    - select_block: {}
    - pickup: {block: $target}
    - plan_slot: {for: $target, layout: {rainbow_lines: {large: {direction: [0, 0]}}}}
