root:
  toy_move: {target: [0, 0, 0], sped: 0.2}
