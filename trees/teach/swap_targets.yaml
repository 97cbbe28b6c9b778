# Seed §II swap: blocks at (-100, 225) mm and (100, 225) mm trade places through (250, 75) mm.
# Gripper targets (m; yaw rad) for `armbt teach --from-targets trees/teach/swap_targets.yaml --out trees/teach/swap.yaml`
# (on the real arm, record the same by hand: `armbt teach --port PORT --out swap.yaml`).
targets:
- xyz: [-0.1, 0.225, 0.1]
  gripper: open
  yaw: 0
- xyz: [-0.1, 0.225, 0.017]
  gripper: open
  yaw: 0
- xyz: [-0.1, 0.225, 0.017]
  gripper: closed
  yaw: 0
- xyz: [-0.1, 0.225, 0.1]
  gripper: closed
  yaw: 0
- xyz: [0.25, 0.075, 0.1]
  gripper: closed
  yaw: 0
- xyz: [0.25, 0.075, 0.022]
  gripper: closed
  yaw: 0
- xyz: [0.25, 0.075, 0.022]
  gripper: open
  yaw: 0
- xyz: [0.25, 0.075, 0.1]
  gripper: open
  yaw: 0
- xyz: [0.1, 0.225, 0.1]
  gripper: open
  yaw: 0
- xyz: [0.1, 0.225, 0.017]
  gripper: open
  yaw: 0
- xyz: [0.1, 0.225, 0.017]
  gripper: closed
  yaw: 0
- xyz: [0.1, 0.225, 0.1]
  gripper: closed
  yaw: 0
- xyz: [-0.1, 0.225, 0.1]
  gripper: closed
  yaw: 0
- xyz: [-0.1, 0.225, 0.022]
  gripper: closed
  yaw: 0
- xyz: [-0.1, 0.225, 0.022]
  gripper: open
  yaw: 0
- xyz: [-0.1, 0.225, 0.1]
  gripper: open
  yaw: 0
- xyz: [0.25, 0.075, 0.1]
  gripper: open
  yaw: 0
- xyz: [0.25, 0.075, 0.017]
  gripper: open
  yaw: 0
- xyz: [0.25, 0.075, 0.017]
  gripper: closed
  yaw: 0
- xyz: [0.25, 0.075, 0.1]
  gripper: closed
  yaw: 0
- xyz: [0.1, 0.225, 0.1]
  gripper: closed
  yaw: 0
- xyz: [0.1, 0.225, 0.022]
  gripper: closed
  yaw: 0
- xyz: [0.1, 0.225, 0.022]
  gripper: open
  yaw: 0
- xyz: [0.1, 0.225, 0.1]
  gripper: open
  yaw: 0
