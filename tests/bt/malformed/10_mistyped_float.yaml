root:
  toy_move: {target: [0, 0, 0], speed: fast}
