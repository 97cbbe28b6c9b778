root:
  toy_move:
    target: [0, 0, 0]
    speed: "900 mm"
