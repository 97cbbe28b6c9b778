# Block colour classes for armbt.vision.blocks, in OpenCV HSV units:
# H 0-179 (degrees / 2), S 0-255, V 0-255. A pixel takes the first class (in this order) whose
# hue range(s), saturation range and value range all contain it; pixels below min_saturation or
# min_value belong to no class (board, arm, tags, shadows). Fit these to your lighting with
# `armbt detect ... --tune`, which prints each detected region's HSV statistics.
min_saturation: 90
min_value: 45
colours:
  pink:   {hue: [[150, 179], [0, 6]], saturation: [90, 165], value: [120, 255]}
  red:    {hue: [[0, 6], [165, 179]], saturation: [150, 255]}
  orange: {hue: [[7, 17]]}
  yellow: {hue: [[18, 34]]}
  green:  {hue: [[35, 88]]}
  blue:   {hue: [[89, 127]]}
  violet: {hue: [[128, 164]]}
