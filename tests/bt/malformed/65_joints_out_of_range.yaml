root:
  move_to: {joints: [0, 0, 0, 0, 7]}
