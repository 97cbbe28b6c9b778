root:
  sequence:
    - success
   - failure
