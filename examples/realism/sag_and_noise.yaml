# Injected case 4: 10 mm of gravity sag at full reach, 5 mm depth noise, fx, fy within 0.5 %.
joints:
  sag_mm: 10
camera:
  depth_noise_mm: 5
  intrinsics_error: 0.005
