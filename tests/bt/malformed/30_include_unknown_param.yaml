root:
  include: {file: ../trees/move_sub.yaml, params: {hieght: 0.1, target: [0, 0, 0]}}
