root:
  sequence:
    - set: {key: h, value: "5 cm"}
    - include: {file: ../trees/port_sub.yaml, in: {height: $h}, out: {done: $finished}}
