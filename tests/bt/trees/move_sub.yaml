tree: move_sub
params:
  target: {type: vector, unit: m, doc: where to go}
  height: {default: "50 mm", type: float, unit: m, min: 0, max: 0.3}
root:
  sequence:
    - toy_move: {target: $target}
    - toy_record: {value: $target, length: $height}
