root:
  sequence:
    - retry: {attempts: 3}
