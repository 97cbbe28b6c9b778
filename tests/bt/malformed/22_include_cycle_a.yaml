root:
  sequence:
    - success
    - include: {file: 22_include_cycle_b.yaml}
