root:
  sequence:
    - dеtect: {}
