root:
  sequence:
    - detect: {}
    - blocks_remaining: {where: red}
