root:
  sequence:
    - detect: {}
    - blocks_remaining:
        where:
          misplaced:
            by_size: {large: {orign: [0.2, -0.1]}}
