tree: dup
root:
  sequence:
    memory: true
    memory: false
    children: [success]
