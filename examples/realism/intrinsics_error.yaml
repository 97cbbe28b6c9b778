# Injected case 2: the camera's true fx, fy differ from the reported ones by up to 1 %, cx, cy by up to 4 px
# (PnP from the tags alone puts the camera 10 mm high; without the depth plane every block reads as a distractor).
camera:
  intrinsics_error: 0.01
  principal_point_px: 4
