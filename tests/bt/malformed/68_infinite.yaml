root:
  toy_move: {target: [0, 0, 0], duration: .inf}
