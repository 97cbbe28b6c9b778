root:
  sequence:
    - set: {key: h, value: "90 deg"}
    - include: {file: ../trees/port_sub.yaml, in: {height: $h}, out: {done: finished}}
