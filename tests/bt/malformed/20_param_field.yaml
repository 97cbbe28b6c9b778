params: {origin: {x: 0.1, y: 0.2}}
root:
  toy_record: {value: $origin.z}
