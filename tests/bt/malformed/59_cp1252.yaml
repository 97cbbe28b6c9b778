tree: café
root: home
