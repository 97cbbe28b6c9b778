root:
  sequence:
    - toy_move: {speed: 0.2}
