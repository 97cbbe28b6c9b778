root:
  sequence:
    - detect: {}
    - select_block: {where: {size: medium}}
