root:
  sequence: [home,
    sleep,
    home
