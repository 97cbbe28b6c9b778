root:
  sequence:
    - detect: {}
    - select_block: {where: {region: positive_half, colur: red}}
