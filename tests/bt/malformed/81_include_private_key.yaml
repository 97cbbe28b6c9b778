root:
  sequence:
    - set: {key: goal, value: [0.1, 0.2, 0.0]}
    - include: ../trees/reads_outer.yaml
