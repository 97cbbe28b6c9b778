root:
  sequence:
    - detect: {}
    - select_block: {where: {colour: [red, bleu]}}
