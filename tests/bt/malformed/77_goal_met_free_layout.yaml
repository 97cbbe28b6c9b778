root:
  sequence:
    - detect: {}
    - goal_met: {layout: {free: {}}}
