root:
  sequence:
    - detect: {}
    - select_block: {}
    - pickup: {block: $target}
    - plan_slot: {for: $target, layout: {stack_on_tags: {tags: [1, 5]}}}
