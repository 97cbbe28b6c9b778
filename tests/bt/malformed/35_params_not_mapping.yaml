root:
  toy_move: [0, 0, 0]
