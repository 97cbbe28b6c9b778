root:
  sequence:
    - set: {key: p, value: "25 kg"}
    - move_to: {position: [0.2, 0.25, 0.1], psi: $p}
