root:
  include: {file: ../trees/move_sub.yaml}
