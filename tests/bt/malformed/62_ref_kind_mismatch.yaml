root:
  sequence:
    - detect: {}
    - select_block: {into: target}
    - pickup: {block: $target}
    - place: {at: $target}
