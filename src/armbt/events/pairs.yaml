# Colour pairs: every block beside the other block of its colour (armbt/events/pairs.py)
event: pairs
title: colour pairs
aliases: [colour_pairs, color_pairs]
time_limit_s: 240
goal_layout: {colour_pairs: {}}
levels:
  pairs-l1:   # 3 pairs of large blocks (red, green, blue), unstacked, positive half-plane
    region: positive
    blocks: [[red, large], [red, large], [green, large], [green, large], [blue, large], [blue, large]]
    rules: {region: positive, count: 6, sizes: {large: 6}, max_level: 1}
