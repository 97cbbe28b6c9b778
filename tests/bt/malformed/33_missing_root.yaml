tree: noroot
params: {a: 1}
