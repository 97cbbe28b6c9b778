root:
  home: {speed: .nan}
