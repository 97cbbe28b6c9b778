# The second: the camera's true fx, fy differ from the reported ones by up to 1 %, cx, cy by up to 4 px
# (before the fix, PnP put the camera 10 mm high and every block read as a distractor).
camera:
  intrinsics_error: 0.01
  principal_point_px: 4
