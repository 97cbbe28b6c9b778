root:
  sequence:
    - home
    - select_block: {where: {colour: red}}
