# The third: 2 mm depth noise and zero-depth pixels along depth edges (block outlines), as an L515 gives
# (before the fix, every block was rejected as "occluded").
camera:
  depth_noise_mm: 2
  depth_holes: 0.1
