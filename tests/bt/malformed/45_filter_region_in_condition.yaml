root:
  sequence:
    - detect: {}
    - while:
        condition: {blocks_remaining: {where: {region: postive_half}}}
        child: detect
