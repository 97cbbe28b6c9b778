root: success
root: failure
