root:
  sequence:
    - toy_record: {value: $blocks}
    - toy_detect: {into: blocks}
