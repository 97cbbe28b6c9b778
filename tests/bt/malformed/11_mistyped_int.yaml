root:
  toy_move: {target: [0, 0, 0], count: 2.5}
