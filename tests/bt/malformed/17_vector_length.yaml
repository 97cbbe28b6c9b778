root:
  toy_move: {target: [0, 0]}
