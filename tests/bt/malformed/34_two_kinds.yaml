root:
  sequence:
    - {toy_move: {target: [0, 0, 0]}, toy_detect: {}}
