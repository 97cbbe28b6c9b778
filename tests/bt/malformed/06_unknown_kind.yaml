root:
  sequense:
    - success
