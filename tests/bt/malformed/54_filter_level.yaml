root:
  sequence:
    - detect: {}
    - select_block: {where: {level: [0, -1]}}
