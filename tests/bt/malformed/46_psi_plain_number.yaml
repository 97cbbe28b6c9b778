root:
  move_to: {position: [0.2, 0.25, 0.1], psi: 90}
