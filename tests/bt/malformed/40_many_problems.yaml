root:
  sequence:
    - toy_mvoe: {}
    - toy_move: {target: [0, 0, 0], speed: -1}
    - inverter: []
    - toy_record: {value: $nothing}
