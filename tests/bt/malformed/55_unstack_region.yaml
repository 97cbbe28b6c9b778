root:
  sequence:
    - detect: {}
    - unstack: {region: tag_bx}
