# The two blocks of the seed's teach-and-repeat swap (armbt run trees/teach_repeat_swap.yaml uses it).
scene: swap
blocks:
  - {colour: red, size: large, x: -100 mm, y: 225 mm}
  - {colour: blue, size: large, x: 100 mm, y: 225 mm}
