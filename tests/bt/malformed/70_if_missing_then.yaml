root:
  if:
    condition: {check: {key: go}}
    than: success
inputs: [go]
