inputs: [n]
root:
  retry: {attempts: $n, child: success}
