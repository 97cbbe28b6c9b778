root:
  inverter:
    - success
    - failure
