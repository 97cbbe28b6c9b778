root:
  sequence:
    - include: {file: does_not_exist.yaml}
