root:
  sequence: [success, failure
  name: x
