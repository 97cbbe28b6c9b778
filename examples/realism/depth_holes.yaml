# Injected case 3: 2 mm depth noise and zero-depth pixels along depth edges (block outlines), as an L515 gives
# (a detector that took a pixel without a return as higher would call every block "occluded").
camera:
  depth_noise_mm: 2
  depth_holes: 0.1
