root:
  parallel: {policy: all}
