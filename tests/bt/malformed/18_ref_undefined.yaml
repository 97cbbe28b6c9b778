params: {height: "10 cm"}
root:
  sequence:
    - toy_detect: {into: blocks}
    - toy_record: {value: $blokcs}
