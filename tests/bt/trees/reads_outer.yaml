tree: reads_outer
root:
  toy_move: {target: $goal}
