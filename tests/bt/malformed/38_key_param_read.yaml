root:
  while:
    condition: {check: {key: go}}
    child: {toy_record: {value: $go}}
