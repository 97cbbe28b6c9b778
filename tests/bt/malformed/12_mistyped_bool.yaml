root:
  toy_move: {target: [0, 0, 0], careful: "yes"}
