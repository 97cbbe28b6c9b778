root:
  sequence:
    - detect: {}
    - select_block: {}
    - pickup: {block: $target}
    - plan_slot: {for: $target, layout: {stack: {at: ["150 mm", "2 s"]}}}
