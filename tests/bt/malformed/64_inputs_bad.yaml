inputs: 3
root: home
