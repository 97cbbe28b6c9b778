inputs: [mode]
root:
  switch: {key: mode, cases: [success, failure]}
