tree: x
parms: {a: 1}
root: success
