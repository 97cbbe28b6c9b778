# Injected case 1: encoder offsets up to +-1.5 deg on every joint, nothing else
# (9.5 mm mean / 19 mm max gripper-point error over the board).
joints:
  offset_deg: 1.5
