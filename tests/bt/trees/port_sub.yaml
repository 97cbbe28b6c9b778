tree: port_sub
inputs:
  height: {type: float, unit: m}
outputs: [done]
root:
  set: {key: done, value: $height}
