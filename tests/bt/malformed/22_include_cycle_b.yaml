root:
  include: 22_include_cycle_a.yaml
