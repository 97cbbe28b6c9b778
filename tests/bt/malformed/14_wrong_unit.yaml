root:
  toy_move: {target: [0, 0, 0], speed: "90 deg"}
