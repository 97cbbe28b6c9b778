root:
  sequence:
    - selector: []
    - success
