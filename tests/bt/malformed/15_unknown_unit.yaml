root:
  toy_move: {target: [0, 0, "3 furlong"]}
